"""DepthNet: ResNet encoder + monodepth2-style DispNet decoder (SC-Depth's depth network).

REFERENCE_FACTS §4: ``num_ch_dec = [16, 32, 64, 128, 256]``; for i = 4..0:
``upconv_i_0`` (ConvBlock in -> dec[i]), nearest upsample ×2, concatenate the skip
``enc[i-1]`` if i > 0, ``upconv_i_1`` (ConvBlock -> dec[i]); disparity heads (reflection
pad + 3×3 conv dec[s] -> 1, sigmoid) at scales s = 0..3, s = 0 full size.
Depth = 1 / (10·sigmoid + 0.01) ∈ [1/10.01, 100] (§1).
NOT the release: ``half_res_decoder`` stops the decoder at H/2 (no level-0 convs) and
upsamples its H/2 disparity bilinearly to full size, for a cheaper step on a CPU.
"""
from __future__ import annotations

import math
import os
from collections.abc import Mapping

import torch
from torch import nn
from torch.nn import functional as F

from scdepth_mini import validate
from scdepth_mini.models.resnet import ResNetEncoder, load_torchvision_state_dict

NUM_CH_DEC = (16, 32, 64, 128, 256)
# the tiny encoder (widths 16..128) gets a decoder of matching width, so the whole
# DepthNet stays small enough to ship (~0.9 M parameters instead of ~2 M)
NUM_CH_DEC_TINY = (16, 24, 32, 64, 128)
MAX_SCALES = 4
DISP_ALPHA, DISP_BETA = 10.0, 0.01  # disp = alpha · sigmoid + beta


def disp_to_depth(disp: torch.Tensor, alpha: float = DISP_ALPHA, beta: float = DISP_BETA) -> torch.Tensor:
    """Map a sigmoid output to depth: ``depth = 1 / (alpha · disp + beta)``.

    Args: disp (B,1,H,W) in [0, 1] (the decoder's sigmoid).
    Returns: depth (B,1,H,W) in [1/(alpha+beta), 1/beta] = [1/10.01, 100] by default.

    >>> disp_to_depth(torch.tensor([0.0, 1.0])).tolist()  # doctest: +ELLIPSIS
    [100.0..., 0.0999...]
    """
    return 1.0 / (alpha * disp + beta)


def depth_to_logit(depth: float, alpha: float = DISP_ALPHA, beta: float = DISP_BETA, name: str = "init_depth") -> float:
    """The sigmoid input that :func:`disp_to_depth` turns into ``depth`` (the inverse map).

    ``depth`` must lie strictly inside (1/(alpha+beta), 1/beta) = (0.0999, 100): the ends
    need an infinite logit (else a ValueError naming ``name``, the caller's argument).
    ``depth_to_logit(1 / (alpha / 2 + beta))`` is 0 (a sigmoid of 0.5).
    """
    lo, hi = 1.0 / (alpha + beta), 1.0 / beta
    if isinstance(depth, bool) or not isinstance(depth, (int, float)) or not lo < depth < hi:
        raise ValueError(f"{name}: expected a number strictly between {lo:.4g} and {hi:.4g} "
                         f"(the depth range of 1/({alpha:g}·sigmoid + {beta:g})), got {depth!r}")
    x = (1.0 / depth - beta) / alpha  # the sigmoid's value, in (0, 1)
    return math.log(x / (1.0 - x))


def conv_block(cin: int, cout: int) -> nn.Sequential:
    """ConvBlock: reflection pad 1 + 3×3 conv (with bias) + ELU; (B,cin,H,W) -> (B,cout,H,W)."""
    return nn.Sequential(nn.ReflectionPad2d(1), nn.Conv2d(cin, cout, 3), nn.ELU(inplace=True))


def disp_head(cin: int) -> nn.Sequential:
    """Disparity head: reflection pad 1 + 3×3 conv -> 1 channel (sigmoid applied in forward)."""
    return nn.Sequential(nn.ReflectionPad2d(1), nn.Conv2d(cin, 1, 3))


class DispDecoder(nn.Module):
    """The DispNet decoder: 5 encoder features -> sigmoid disparities at ``num_scales`` scales.

    Args:
        num_ch_enc: the encoder's 5 channel counts, e.g. [64,64,128,256,512].
        num_scales: heads at scales 0..num_scales-1 (only those are built, so every
            parameter is used; ``num_scales=4`` is the full reference decoder).
        half_res_decoder: NOT the release: no level 0 (``upconv_0_*``, ``dispconv_0``);
            the scale-0 output is the scale-1 disparity upsampled bilinearly ×2 (a head at
            scale 1 is built even when ``num_scales == 1``).

    ``forward(feats)``: feats = 5 tensors (B,enc[i],H/2^(i+1),W/2^(i+1)) -> list of
    ``num_scales`` tensors (B,1,H/2^s,W/2^s) in [0, 1], full size first.
    """

    def __init__(self, num_ch_enc: list[int], num_scales: int = 1, num_ch_dec=NUM_CH_DEC,
                 half_res_decoder: bool = False):
        super().__init__()
        self.num_ch_enc, self.num_scales = list(num_ch_enc), num_scales
        self.first_level = 1 if half_res_decoder else 0  # the finest level built
        dec, enc = tuple(num_ch_dec), self.num_ch_enc
        self.convs = nn.ModuleDict()
        for i in range(4, self.first_level - 1, -1):
            cin = enc[-1] if i == 4 else dec[i + 1]
            self.convs[f"upconv_{i}_0"] = conv_block(cin, dec[i])
            self.convs[f"upconv_{i}_1"] = conv_block(dec[i] + (enc[i - 1] if i > 0 else 0), dec[i])
        for s in range(self.first_level, max(num_scales, self.first_level + 1)):
            self.convs[f"dispconv_{s}"] = disp_head(dec[s])

    def forward(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        x = feats[-1]  # (B,enc[4],H/32,W/32)
        disps: list[torch.Tensor] = [None] * max(self.num_scales, self.first_level + 1)  # type: ignore[list-item]
        for i in range(4, self.first_level - 1, -1):
            x = self.convs[f"upconv_{i}_0"](x)
            x = F.interpolate(x, scale_factor=2.0, mode="nearest")  # (B,dec[i],H/2^i,W/2^i)
            if i > 0:
                x = torch.cat([x, feats[i - 1]], 1)
            x = self.convs[f"upconv_{i}_1"](x)
            if i < len(disps):
                disps[i] = torch.sigmoid(self.convs[f"dispconv_{i}"](x))  # (B,1,H/2^i,W/2^i)
        if self.first_level:  # (B,1,H/2,W/2) -> (B,1,H,W)
            disps[0] = F.interpolate(disps[1], scale_factor=2.0, mode="bilinear", align_corners=False)
        return disps[:self.num_scales]


class DepthNet(nn.Module):
    """SC-Depth's depth network: image -> z-depth.

    Args:
        encoder: ``"resnet18"`` (the paper's KITTI/NYU model), ``"resnet50"`` or ``"tiny"``.
        num_scales: 1 (SC-Depth: a single full-resolution output) up to 4 (the
            multi-scale ablation).
        pretrained_state_dict: optional torchvision ResNet ``state_dict`` or ``.pth`` path
            for the encoder (see :func:`load_torchvision_state_dict`); nothing is downloaded.
        init_depth: NOT the release: the depth an untrained network predicts about
            everywhere, set through the disparity heads' biases (:func:`depth_to_logit`;
            their weights keep PyTorch's initialisation). None (the release): the biases'
            default initialisation, a sigmoid near 0.5, a depth near 0.2. Monocular training
            keeps roughly the scale it starts at, so this chooses where in [0.0999, 100]
            the scene's depths end up (book chapter 9).
        half_res_decoder: NOT the release: the decoder stops at H/2 and its disparity is
            upsampled bilinearly to H×W (:class:`DispDecoder`); at 96×320 that takes 42 %
            off the tiny DepthNet's forward and backward time on a CPU (book chapter 9).

    ``forward(img)``: img (B,3,H,W), the normalised image ``(x - 0.45) / 0.225`` with x in
    [0, 1], H and W divisible by 32. Returns depth (B,1,H,W) in [1/10.01, 100] when
    ``num_scales == 1``, else a list of ``num_scales`` depths (B,1,H/2^s,W/2^s), full size first.
    """

    def __init__(self, encoder: str = "resnet18", num_scales: int = 1,
                 pretrained_state_dict: "Mapping[str, torch.Tensor] | str | os.PathLike | None" = None,
                 init_depth: "float | None" = None, half_res_decoder: bool = False):
        super().__init__()
        validate.choice("num_scales", num_scales, list(range(1, MAX_SCALES + 1)))
        validate.flag("half_res_decoder", half_res_decoder)
        self.num_scales = num_scales
        self.encoder = ResNetEncoder(encoder, in_channels=3)
        if pretrained_state_dict is not None:
            load_torchvision_state_dict(self.encoder, pretrained_state_dict)
        self.decoder = DispDecoder(self.encoder.num_ch_enc, num_scales,
                                   NUM_CH_DEC_TINY if encoder == "tiny" else NUM_CH_DEC, half_res_decoder)
        if init_depth is not None:
            bias = depth_to_logit(init_depth)
            with torch.no_grad():
                for name, head in self.decoder.convs.items():
                    if name.startswith("dispconv_"):
                        head[1].bias.fill_(bias)

    def forward(self, img: torch.Tensor) -> "torch.Tensor | list[torch.Tensor]":
        check_divisible("img", img, channels=3)
        depths = [disp_to_depth(d) for d in self.decoder(self.encoder(img))]
        return depths[0] if self.num_scales == 1 else depths


def check_divisible(name: str, img: torch.Tensor, channels: int, factor: int = 32) -> None:
    """Check that ``img`` is (B,channels,H,W) with H and W divisible by ``factor`` (the
    encoder's total stride, so skips and upsampled features line up) and at least
    2·factor (the decoder's reflection padding needs a 2×2 bottleneck)."""
    validate.tensor(name, img, (None, channels, None, None))
    h, w = img.shape[-2:]
    if h % factor or w % factor or min(h, w) < 2 * factor:
        raise ValueError(f"{name}: expected H and W divisible by {factor} and at least {2 * factor}, "
                         f"got {tuple(img.shape)}; resize or crop to e.g. "
                         f"{max(2 * factor, h // factor * factor)}x{max(2 * factor, w // factor * factor)}")
