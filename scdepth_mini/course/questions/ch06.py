"""Chapter 06 — the depth and pose networks: the sigmoid → depth mapping, and the parameter
counts of a ResNet stage and of the DispNet decoder (the library's
:mod:`scdepth_mini.models`)."""
from __future__ import annotations

import torch

from scdepth_mini.course.questions.inputs import generator, size, uniform
from scdepth_mini.course.registry import question
from scdepth_mini.models import depth_net
from scdepth_mini.models.resnet import BasicBlock, count_parameters, make_stage

MODEL_NAMES = ("count_parameters", "make_stage", "BasicBlock", "Bottleneck", "ResNetEncoder",
               "DispDecoder", "DepthNet", "PoseNet", "conv_block", "disp_head", "conv3x3", "conv1x1")


def _disp_to_depth(disp):
    return depth_net.disp_to_depth(disp)


def _disp_edge():
    return [{"disp": torch.tensor([[[[0.0, 1.0], [0.5, 1e-6]]]])},  # both ends of the range
            {"disp": uniform(generator(61), (2, 1, 3, 2), dtype=torch.float64)}]


@question("disp_to_depth", chapter="06", points=1, reference=_disp_to_depth, edge=_disp_edge,
          rtol=1e-5, atol=1e-6, library=("DepthNet",),
          hint="the sigmoid output is first stretched and shifted into a disparity range whose "
               "inverse spans the depths the docstring names; check disp = 0 and disp = 1 by hand.")
def _disp_cases(seed: int) -> dict:
    g = generator(seed)
    return {"disp": uniform(g, (size(g, 1, 3), 1, size(g, 2, 6), size(g, 2, 7)))}


def _stage_parameters(cin, planes, blocks, stride):
    return count_parameters(make_stage(BasicBlock, cin, planes, blocks, stride))


def _stage_edge():
    return [{"cin": 64, "planes": 64, "blocks": 2, "stride": 1},  # resnet18's layer1: no shortcut conv
            {"cin": 64, "planes": 128, "blocks": 2, "stride": 2},  # resnet18's layer2
            {"cin": 16, "planes": 32, "blocks": 1, "stride": 1}]  # wider, same resolution: a shortcut


@question("stage_parameters", chapter="06", points=2, reference=_stage_parameters, edge=_stage_edge,
          rtol=0, atol=0, library=MODEL_NAMES,
          hint="a basic block has two 3×3 convolutions without bias, each followed by a BatchNorm "
               "with a learnt scale and shift per channel (its running statistics are buffers); "
               "only the first block of a stage may need a 1×1 shortcut, and only when the "
               "resolution or the width changes.")
def _stage_cases(seed: int) -> dict:
    g = generator(seed)
    cin, planes = 8 * size(g, 1, 24), 8 * size(g, 1, 24)
    return {"cin": cin, "planes": planes, "blocks": size(g, 1, 3), "stride": size(g, 1, 2)}


def _decoder_parameters(num_ch_enc, num_ch_dec, num_scales):
    return count_parameters(depth_net.DispDecoder(num_ch_enc, num_scales, num_ch_dec))


def _decoder_edge():
    return [{"num_ch_enc": [64, 64, 128, 256, 512], "num_ch_dec": [16, 32, 64, 128, 256], "num_scales": 1},
            {"num_ch_enc": [64, 64, 128, 256, 512], "num_ch_dec": [16, 32, 64, 128, 256], "num_scales": 4},
            {"num_ch_enc": [16, 16, 32, 64, 128], "num_ch_dec": [16, 24, 32, 64, 128], "num_scales": 1}]


@question("decoder_parameters", chapter="06", points=2, reference=_decoder_parameters, edge=_decoder_edge,
          rtol=0, atol=0, library=MODEL_NAMES,
          hint="walk the decoder from level 4 down to 0: two conv blocks per level (3×3, with "
               "bias), the second one also sees the encoder's skip feature except at level 0; "
               "then one 3×3 head (with bias) per output scale. Check your count on resnet18's "
               "widths against the library's DepthNet.")
def _decoder_cases(seed: int) -> dict:
    g = generator(seed)
    enc = [8 * size(g, 1, 8) * 2 ** min(i, 3) for i in range(5)]
    dec = [8 * size(g, 1, 4) * 2 ** i for i in range(5)]
    return {"num_ch_enc": enc, "num_ch_dec": dec, "num_scales": size(g, 1, 4)}
