"""The settings of a training run (layer 2): ``TrainConfig``, its presets, the pose sources.

``TrainConfig`` is everything :func:`scdepth_mini.train.train` depends on; it is saved inside
every checkpoint and checked on construction (each bad field a ValueError naming it).
``scdepth_mini.train`` re-exports every name here.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import scdepth_mini.validate as validation
from scdepth_mini.data import SCENES
from scdepth_mini.data.scenes import MAX_DEPTH
from scdepth_mini.data.sources import check_data_options
from scdepth_mini.models import depth_to_logit
from scdepth_mini.loss_config import LossConfig

# where the warps' poses come from: PoseNet, or (a diagnostic, "what if ego-motion were perfect")
# the snippet's ground-truth T_src_tgt with its translation in units of half the scene's depth
# cap (40 m corridor, 5 m room). In metres the first warps see ~50× too much parallax for
# DepthNet's initial ~0.2 and it runs to its 100 cap and stays there (measured on the corridor).
POSE_SOURCES = ("net", "gt")


def gt_pose_unit(scene: str) -> float:
    """Metres per translation unit of ``pose_source="gt"`` runs (their depth comes out in it)."""
    return MAX_DEPTH[scene] / 2


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on; saved inside every checkpoint."""
    scene: str = "corridor"          # synthetic scene to train on ("corridor" | "room")
    height: int = 64                 # image size; multiples of 32, at least 64
    width: int = 224
    train_frames: int = 120          # frames rendered for training, split over the sequences
    train_sequences: int = 1         # training videos (scene layouts seed, seed+1, ...)
    val_frames: int = 24             # held-out frames (another seed) for validation
    offset: int = 1                  # sources at t ± offset
    num_moving: int = 1              # independently moving objects in the scene
    antialias: bool = False          # area-sampled pixels in the renders (render_sequence); False: one ray each
    encoder: str = "tiny"            # DepthNet encoder: "tiny" | "resnet18" | "resnet50"
    pose_encoder: str = "tiny"       # PoseNet encoder: "tiny" | "resnet18"
    batch_size: int = 4
    lr: float = 1e-4                 # Adam, betas (0.9, 0.999) as the authors
    pose_lr: "float | None" = None   # PoseNet's own Adam lr (None: ``lr``, one rate as the authors)
    steps: int = 200                 # optimiser steps in total
    augment: bool = True             # flip + scale + crop (the release's augmentation)
    rectify: "str | None" = None     # weak rectification of the sources: None | "orb" | "gt" (Table 4 "WR")
    pose_source: str = "net"         # "net": PoseNet (the method); "gt": the true poses (a diagnostic)
    loss: LossConfig = field(default_factory=LossConfig)
    val_every: int = 100             # steps between validations (0: only at the end)
    checkpoint_every: int = 0        # steps between checkpoints (0: only at the end)
    ema: float = 0.0                 # decay of a moving average of the weights (0: off, as the authors)
    init_depth: "float | None" = None  # NOT the release: DepthNet's depth at initialisation (None: ≈ 0.2)
    half_res_decoder: bool = False   # NOT the release: DepthNet's decoder stops at H/2, upsampled ×2
    pose_refine: int = 0             # NOT the release: Gauss-Newton steps on each PoseNet pose before the loss (0: off)
    pose_refine_start: int = 300     # the first step that refines (DepthNet's depth roughly right by then)
    pose_refine_stride: int = 1      # the refinement fits every s-th pixel along each axis (about s² times cheaper)
    floating_start: int = 500        # the first step whose loss drops floating pixels and pulls them down (loss.floating_margin, w_contact)
    late_ssim_start: "int | None" = None  # NOT the release: from this step on Eq. 2's SSIM weight is late_ssim_weight (None: never)
    late_ssim_weight: float = 0.0    # loss.ssim_weight from late_ssim_start on (0: the clamped L1 alone)
    stack_frames: bool = False       # one call of each network a step, inputs stacked, BatchNorm per frame (faster)
    pose_passes: int = 2             # PoseNet passes a pair: 2 both ways (the release); 1 (NOT the release) T_tgt_src = T_src_tgt⁻¹
    seed: int = 0
    device: str = "cpu"              # "cpu" | "cuda" | "auto"
    workers: int = 0                 # processes reading and augmenting snippets ahead (0: this one; same results)
    data: "str | None" = None        # your frames instead of ``scene``: a prepared folder, a frame folder or a video
    data_step: int = 1               # keep every data_step-th frame of ``data`` (30 fps → KITTI's 10: 3)
    data_fov: "float | None" = None  # horizontal field of view (degrees) when ``data`` has no cam.txt

    def __post_init__(self):
        if self.scene not in SCENES:
            raise ValueError(f"TrainConfig.scene: expected one of {list(SCENES)}, got {self.scene!r}")
        for name in ("height", "width"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 64 or value % 32:
                raise ValueError(f"TrainConfig.{name}: expected a multiple of 32 (≥ 64), got {value!r}")
        counts = {"train_frames": 1, "train_sequences": 1, "val_frames": 1, "batch_size": 1, "steps": 1, "offset": 1,
                  "pose_refine": 0, "pose_refine_start": 0, "pose_refine_stride": 1,
                  "floating_start": 0}  # field: its least value
        for name, least in counts.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                raise ValueError(f"TrainConfig.{name}: expected an int ≥ {least}, got {value!r}")
        start, late = self.late_ssim_start, self.late_ssim_weight
        if start is not None and (isinstance(start, bool) or not isinstance(start, int) or start < 0):
            raise ValueError(f"TrainConfig.late_ssim_start: expected None or an int ≥ 0, got {start!r}")
        if isinstance(late, bool) or not isinstance(late, (int, float)) or not 0 <= late <= 1:
            raise ValueError(f"TrainConfig.late_ssim_weight: expected a number in [0, 1], got {late!r}")
        for name in ("lr",) + (("pose_lr",) if self.pose_lr is not None else ()):
            value = getattr(self, name)
            if not (isinstance(value, float) and math.isfinite(value) and value > 0):
                raise ValueError(f"TrainConfig.{name}: expected a positive float, got {value!r}")
        if not (isinstance(self.ema, float) and 0.0 <= self.ema < 1.0):
            raise ValueError(f"TrainConfig.ema: expected a float in [0, 1) (0: no weight average), got {self.ema!r}")
        if self.init_depth is not None:
            depth_to_logit(self.init_depth, name="TrainConfig.init_depth")
        validation.flag("TrainConfig.half_res_decoder", self.half_res_decoder)
        validation.flag("TrainConfig.antialias", self.antialias)
        validation.flag("TrainConfig.stack_frames", self.stack_frames)
        check_pose_passes("TrainConfig.pose_passes", self.pose_passes)
        if self.rectify not in (None, "orb", "gt"):
            raise ValueError(f"TrainConfig.rectify: expected None, 'orb' or 'gt', got {self.rectify!r}")
        if self.pose_source not in POSE_SOURCES:
            raise ValueError(f"TrainConfig.pose_source: expected one of {list(POSE_SOURCES)}, got {self.pose_source!r}")
        if self.device not in ("cpu", "cuda", "auto"):
            raise ValueError(f"TrainConfig.device: expected 'cpu', 'cuda' or 'auto', got {self.device!r}")
        if self.data is not None:
            if not (isinstance(self.data, str) and self.data):
                raise ValueError(f"TrainConfig.data: expected a path (str) or None, got {self.data!r}")
            if self.antialias:
                raise ValueError(f"TrainConfig.antialias: renders the synthetic scenes' pixels; data={self.data!r} "
                                 "is read from files, not rendered (leave antialias False)")
            for name in ("rectify", "pose_source"):
                if getattr(self, name) == "gt":
                    raise ValueError(f"TrainConfig.{name}: 'gt' needs ground-truth poses, which data={self.data!r} "
                                     "does not have (rectify: use 'orb')")
        check_data_options(self.data_step, self.data_fov)
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 0:
            raise ValueError(f"TrainConfig.workers: expected an int ≥ 0 (0: load in this process), "
                             f"got {self.workers!r}")

    @classmethod
    def preset(cls, name: str, **overrides) -> "TrainConfig":
        """Named settings: "cpu-tiny" (CI), "cpu-small" (a laptop), "paper" (the authors')."""
        if name not in PRESETS:
            raise ValueError(f"preset: expected one of {list(PRESETS)}, got {name!r}")
        return replace(cls(**PRESETS[name]), **overrides)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        d = dict(d)
        d["loss"] = LossConfig(**d.get("loss", {}))
        return cls(**d)


PRESETS = {
    "cpu-tiny": dict(height=64, width=224, train_frames=40, val_frames=12, steps=20, batch_size=2, val_every=0),
    "cpu-small": dict(height=128, width=416, train_frames=300, val_frames=40, steps=3000, batch_size=4),
    "paper": dict(height=256, width=832, train_frames=2000, val_frames=200, encoder="resnet18",
                  pose_encoder="resnet18", batch_size=4, steps=200_000, val_every=1000,
                  checkpoint_every=1000, loss=LossConfig.official()),
}


def check_pose_passes(name: str, passes) -> None:
    """``passes`` must be the int 1 or 2 (PoseNet passes per pair); else a ValueError naming ``name``."""
    if isinstance(passes, bool) or not isinstance(passes, int) or passes not in (1, 2):
        raise ValueError(f"{name}: expected 1 (one PoseNet pass per pair, the reverse pose its inverse) "
                         f"or 2 (both ways, the release), got {passes!r}")

