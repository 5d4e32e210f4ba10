"""PoseNet: a 6-channel ResNet encoder + a small conv decoder -> the 6-DoF pose of T_src_tgt.

REFERENCE_FACTS §4: input ``cat([img_tgt, img_src], 1)``; the first conv is the RGB one
duplicated along the input channels and halved when pretrained weights are loaded; decoder
1×1 conv 512->256 + ReLU ("squeeze"), 3×3 256->256 + ReLU, 3×3 256->256 + ReLU,
1×1 256->6; spatial mean; ``pose = 0.01 · out``. For ``tiny`` the 512/256 become the
encoder's last width and half of it (128/64).
"""
from __future__ import annotations

import os
from collections.abc import Mapping

import torch
from torch import nn

from scdepth_mini import validate
from scdepth_mini.models.depth_net import check_divisible
from scdepth_mini.models.resnet import ResNetEncoder, load_torchvision_state_dict

POSE_SCALE = 0.01  # keeps the initial poses small (the authors' constant)


class PoseDecoder(nn.Module):
    """Last encoder feature (B,cin,h,w) -> pose vector (B,6) = 0.01 · spatial mean of the convs.

    Args: cin: the encoder's last width (512 for resnet18); hidden = cin // 2.
    """

    def __init__(self, cin: int):
        super().__init__()
        hidden = cin // 2
        self.squeeze = nn.Conv2d(cin, hidden, 1)
        self.pose_0 = nn.Conv2d(hidden, hidden, 3, padding=1)
        self.pose_1 = nn.Conv2d(hidden, hidden, 3, padding=1)
        self.pose_2 = nn.Conv2d(hidden, 6, 1)
        self.relu = nn.ReLU()

    def forward(self, feat: torch.Tensor) -> torch.Tensor:
        x = self.relu(self.squeeze(feat))
        x = self.relu(self.pose_0(x))
        x = self.relu(self.pose_1(x))
        out = self.pose_2(x).mean(dim=(2, 3))  # (B,6,h,w) -> (B,6)
        return POSE_SCALE * out


class PoseNet(nn.Module):
    """SC-Depth's pose network: an image pair -> pose vector of ``T_src_tgt``.

    Args:
        encoder: ``"resnet18"`` (the paper's) or ``"tiny"``.
        pretrained_state_dict: optional torchvision ResNet ``state_dict`` or ``.pth`` path;
            its RGB ``conv1`` is duplicated and halved for the 6 input channels.

    ``forward(img_tgt, img_src)``: two normalised images (B,3,H,W) of the same shape, H and
    W divisible by 32. Returns pose_vec (B,6) = ``[tx,ty,tz,rx,ry,rz]`` (Euler radians, the
    :mod:`scdepth_mini.geometry` convention) of ``T_src_tgt``, which moves target points
    into the source camera. The inverse pose is a second pass ``PoseNet(img_src, img_tgt)``.
    """

    def __init__(self, encoder: str = "resnet18",
                 pretrained_state_dict: "Mapping[str, torch.Tensor] | str | os.PathLike | None" = None):
        super().__init__()
        validate.choice("encoder", encoder, ["resnet18", "tiny"])
        self.encoder = ResNetEncoder(encoder, in_channels=6)
        if pretrained_state_dict is not None:
            load_torchvision_state_dict(self.encoder, pretrained_state_dict)
        self.decoder = PoseDecoder(self.encoder.num_ch_enc[-1])

    def forward(self, img_tgt: torch.Tensor, img_src: torch.Tensor) -> torch.Tensor:
        check_divisible("img_tgt", img_tgt, channels=3)
        check_divisible("img_src", img_src, channels=3)
        if img_src.shape != img_tgt.shape:
            raise ValueError(f"img_src: expected the shape of img_tgt {tuple(img_tgt.shape)}, "
                             f"got {tuple(img_src.shape)}")
        validate.same_kind("img_tgt", img_tgt, img_src=img_src)
        feats = self.encoder(torch.cat([img_tgt, img_src], 1))  # (B,6,H,W) in
        return self.decoder(feats[-1])
