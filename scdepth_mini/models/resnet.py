"""ResNet encoders with torchvision's exact topology and ``state_dict`` keys (layer 2, torch only).

Three encoders, each returning 5 feature maps at 1/2, 1/4, 1/8, 1/16 and 1/32 of the input:

=========  ==========================  ====================  ==========================
name       blocks                      ``num_ch_enc``        parameters (in_channels=3)
=========  ==========================  ====================  ==========================
resnet18   BasicBlock [2, 2, 2, 2]     [64,64,128,256,512]   11,176,512 (torchvision
                                                             11,689,512 minus fc 513,000)
resnet50   Bottleneck [3, 4, 6, 3]     [64,256,512,1024,     23,508,032 (torchvision
           (stride on the 3×3, v1.5)   2048]                 25,557,032 minus fc 2,049,000)
tiny       BasicBlock [1, 1, 1, 1],    [16,16,32,64,128]     309,456 (for CPU training on
           widths 16/16/32/64/128                            small images)
=========  ==========================  ====================  ==========================

Module names follow torchvision (``conv1``, ``bn1``, ``layer3.1.conv2``,
``layer2.0.downsample.0`` …) so a torchvision ResNet ``state_dict`` loads with
:func:`load_torchvision_state_dict`; torchvision's classifier ``fc`` is not part of the
encoder and its keys are ignored. Nothing is ever downloaded.
"""
from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

import torch
from torch import nn

from scdepth_mini import validate

# name -> (block type, blocks per stage, stem width, stage widths before expansion)
ARCHS = {
    "resnet18": ("basic", (2, 2, 2, 2), 64, (64, 128, 256, 512)),
    "resnet50": ("bottleneck", (3, 4, 6, 3), 64, (64, 128, 256, 512)),
    "tiny": ("basic", (1, 1, 1, 1), 16, (16, 32, 64, 128)),
}


class FrameBatchNorm2d(nn.BatchNorm2d):
    """``nn.BatchNorm2d`` (the same parameters, buffers and state_dict keys) that can normalise
    a stack of frames as if each had had its own call.

    While ``frames`` is k > 1 (set by :func:`frames_apart`) a training-mode forward on
    (k·B,C,H,W) normalises each slice of B with that slice's own batch statistics and updates
    the running statistics slice after slice, in stack order: the outputs, running mean and
    variance and ``num_batches_tracked`` of k separate calls, from one call of the layers
    around it. In eval mode (running statistics) and with ``frames`` 1 it is nn.BatchNorm2d.
    """

    frames = 1

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.frames == 1 or not self.training:
            return super().forward(x)
        if x.shape[0] % self.frames:
            raise ValueError(f"x: expected a batch of {self.frames} equal slices (frames_apart), "
                             f"got {x.shape[0]} rows")
        return torch.cat([super(FrameBatchNorm2d, self).forward(part) for part in x.chunk(self.frames)])


@contextmanager
def frames_apart(net: nn.Module, frames: int) -> Iterator[nn.Module]:
    """Within the block, ``net``'s BatchNorm layers (:class:`FrameBatchNorm2d`) treat each
    forward's batch as ``frames`` stacked calls of equal size (outputs and running statistics
    as separate calls give); afterwards they are plain again. Yields ``net``."""
    if not isinstance(frames, int) or isinstance(frames, bool) or frames < 1:
        raise ValueError(f"frames: expected an int ≥ 1, got {frames!r}")
    layers = [m for m in net.modules() if isinstance(m, FrameBatchNorm2d)]
    for m in layers:
        m.frames = frames
    try:
        yield net
    finally:
        for m in layers:
            m.frames = 1


def conv3x3(cin: int, cout: int, stride: int = 1) -> nn.Conv2d:
    """3×3 convolution, padding 1, no bias (torchvision's ``conv3x3``)."""
    return nn.Conv2d(cin, cout, 3, stride=stride, padding=1, bias=False)


def conv1x1(cin: int, cout: int, stride: int = 1) -> nn.Conv2d:
    """1×1 convolution, no bias (torchvision's ``conv1x1``)."""
    return nn.Conv2d(cin, cout, 1, stride=stride, bias=False)


class BasicBlock(nn.Module):
    """Two 3×3 convs with a residual: (B,cin,H,W) -> (B,planes,H/stride,W/stride)."""

    expansion = 1

    def __init__(self, cin: int, planes: int, stride: int = 1, downsample: nn.Module | None = None):
        super().__init__()
        self.conv1 = conv3x3(cin, planes, stride)
        self.bn1 = FrameBatchNorm2d(planes)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = conv3x3(planes, planes)
        self.bn2 = FrameBatchNorm2d(planes)
        self.downsample = downsample

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + identity)


class Bottleneck(nn.Module):
    """1×1 -> 3×3 (strided, torchvision v1.5) -> 1×1 ×4 with a residual:
    (B,cin,H,W) -> (B,4·planes,H/stride,W/stride)."""

    expansion = 4

    def __init__(self, cin: int, planes: int, stride: int = 1, downsample: nn.Module | None = None):
        super().__init__()
        self.conv1 = conv1x1(cin, planes)
        self.bn1 = FrameBatchNorm2d(planes)
        self.conv2 = conv3x3(planes, planes, stride)
        self.bn2 = FrameBatchNorm2d(planes)
        self.conv3 = conv1x1(planes, planes * self.expansion)
        self.bn3 = FrameBatchNorm2d(planes * self.expansion)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = downsample

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.relu(self.bn2(self.conv2(out)))
        out = self.bn3(self.conv3(out))
        return self.relu(out + identity)


BLOCKS = {"basic": BasicBlock, "bottleneck": Bottleneck}


def make_stage(block: type, cin: int, planes: int, blocks: int, stride: int) -> nn.Sequential:
    """One ResNet stage (``layerN``); block 0 gets ``downsample`` = 1×1 conv + BN when the
    stride or width changes. Returns (B,cin,H,W) -> (B,planes·expansion,H/stride,W/stride)."""
    cout = planes * block.expansion
    downsample = None
    if stride != 1 or cin != cout:
        downsample = nn.Sequential(conv1x1(cin, cout, stride), FrameBatchNorm2d(cout))
    layers = [block(cin, planes, stride, downsample)]
    layers += [block(cout, planes) for _ in range(1, blocks)]
    return nn.Sequential(*layers)


class ResNetEncoder(nn.Module):
    """A torchvision-layout ResNet without ``avgpool``/``fc``, returning 5 feature levels.

    Args:
        name: ``"resnet18"``, ``"resnet50"`` or ``"tiny"`` (see the module docstring).
        in_channels: input channels (3 for an image, 6 for PoseNet's image pair).

    Attributes:
        num_ch_enc: channels of the 5 features, e.g. [64,64,128,256,512] for resnet18.

    ``forward(x)``: x (B,in_channels,H,W) -> list of 5 tensors
    ``[relu(bn1(conv1 x)) (B,c0,H/2,W/2), layer1(maxpool(.)) (B,c1,H/4,W/4),
    layer2 (B,c2,H/8,W/8), layer3 (B,c3,H/16,W/16), layer4 (B,c4,H/32,W/32)]``
    (sizes rounded up, as strided convs do).
    """

    def __init__(self, name: str = "resnet18", in_channels: int = 3):
        super().__init__()
        validate.choice("name", name, list(ARCHS))
        if not isinstance(in_channels, int) or in_channels < 1:
            raise ValueError(f"in_channels: expected a positive int, got {in_channels!r}")
        kind, blocks, stem, widths = ARCHS[name]
        block = BLOCKS[kind]
        self.name, self.in_channels = name, in_channels
        self.conv1 = nn.Conv2d(in_channels, stem, 7, stride=2, padding=3, bias=False)
        self.bn1 = FrameBatchNorm2d(stem)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, stride=2, padding=1)
        cin = stem
        for i, (planes, n) in enumerate(zip(widths, blocks)):
            self.add_module(f"layer{i + 1}", make_stage(block, cin, planes, n, 1 if i == 0 else 2))
            cin = planes * block.expansion
        self.num_ch_enc = [stem] + [w * block.expansion for w in widths]
        init_weights(self)

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        validate.tensor("x", x, (None, self.in_channels, None, None))
        f0 = self.relu(self.bn1(self.conv1(x)))  # (B,c0,H/2,W/2)
        f1 = self.layer1(self.maxpool(f0))  # (B,c1,H/4,W/4)
        f2 = self.layer2(f1)  # (B,c2,H/8,W/8)
        f3 = self.layer3(f2)  # (B,c3,H/16,W/16)
        f4 = self.layer4(f3)  # (B,c4,H/32,W/32)
        return [f0, f1, f2, f3, f4]


def init_weights(module: nn.Module) -> None:
    """torchvision's ResNet init: Kaiming-normal (fan_out, ReLU) convs, BN weight 1 / bias 0."""
    for m in module.modules():
        if isinstance(m, nn.Conv2d):
            nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
        elif isinstance(m, nn.BatchNorm2d):
            nn.init.ones_(m.weight)
            nn.init.zeros_(m.bias)


def count_parameters(module: nn.Module, trainable_only: bool = False) -> int:
    """Number of scalar parameters of ``module`` (buffers such as BN statistics excluded)."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad or not trainable_only)


def _expand_first_conv(w: torch.Tensor, in_channels: int) -> torch.Tensor:
    """(C,3,k,k) RGB weights -> (C,in_channels,k,k): repeated along the input channels and
    divided by the repeat count, e.g. ``cat([w, w], 1) / 2`` for 6 channels (the authors'
    PoseNet init, so a pair of identical images gives the RGB response)."""
    reps = in_channels // 3
    return torch.cat([w] * reps, 1) / reps


def load_torchvision_state_dict(encoder: ResNetEncoder,
                                state_dict: "Mapping[str, torch.Tensor] | str | os.PathLike") -> ResNetEncoder:
    """Copy a torchvision ResNet ``state_dict`` (or a ``.pth`` saved with ``torch.save``) into ``encoder``.

    ``fc.*`` keys are ignored; every other key must match the encoder exactly (names and
    shapes). ``*.num_batches_tracked`` may be absent (torchvision's older ``.pth`` files
    predate it). For ``in_channels`` a multiple of 3 other than 3, RGB ``conv1.weight``
    (64,3,7,7) is expanded by :func:`_expand_first_conv`. Raises ``ValueError`` naming the
    missing, unexpected or misshapen keys. Returns ``encoder`` (loaded in place).
    """
    if isinstance(state_dict, (str, os.PathLike)):
        state_dict = torch.load(state_dict, map_location="cpu", weights_only=True)
    if not isinstance(state_dict, Mapping):
        raise TypeError(f"state_dict: expected a dict or a path to a .pth file, got {type(state_dict).__name__}")
    given = {k: v for k, v in state_dict.items() if not k.startswith("fc.")}
    own = encoder.state_dict()
    w = given.get("conv1.weight")
    if (isinstance(w, torch.Tensor) and w.dim() == 4 and w.shape[1] == 3
            and encoder.in_channels != 3 and encoder.in_channels % 3 == 0):
        given["conv1.weight"] = _expand_first_conv(w, encoder.in_channels)
    missing = sorted(k for k in own if k not in given and not k.endswith("num_batches_tracked"))
    unexpected = sorted(k for k in given if k not in own)
    misshapen = sorted(f"{k}: expected {tuple(own[k].shape)}, got {tuple(torch.as_tensor(v).shape)}"
                       for k, v in given.items() if k in own and tuple(torch.as_tensor(v).shape) != tuple(own[k].shape))
    problems = [f"{what}: {', '.join(keys)}" for what, keys in
                (("missing keys", missing), ("unexpected keys", unexpected), ("shape mismatches", misshapen)) if keys]
    if problems:
        raise ValueError(f"state_dict: does not fit ResNetEncoder({encoder.name!r}, "
                         f"in_channels={encoder.in_channels}); " + "; ".join(problems))
    encoder.load_state_dict(given)  # BatchNorm fills in an absent num_batches_tracked itself
    return encoder
