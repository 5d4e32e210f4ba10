"""The networks (layer 2, torch only): ResNet encoders, DepthNet and PoseNet.

``DepthNet(encoder)(img)`` -> depth (B,1,H,W) in [1/10.01, 100];
``PoseNet(encoder)(img_tgt, img_src)`` -> pose_vec (B,6) of ``T_src_tgt``.
"""
from scdepth_mini.models.depth_net import DepthNet, DispDecoder, depth_to_logit, disp_to_depth
from scdepth_mini.models.pose_net import PoseDecoder, PoseNet
from scdepth_mini.models.resnet import (FrameBatchNorm2d, ResNetEncoder, count_parameters, frames_apart,
                                        load_torchvision_state_dict)

__all__ = ["DepthNet", "DispDecoder", "FrameBatchNorm2d", "PoseDecoder", "PoseNet", "ResNetEncoder",
           "count_parameters", "frames_apart", "depth_to_logit", "disp_to_depth", "load_torchvision_state_dict"]
