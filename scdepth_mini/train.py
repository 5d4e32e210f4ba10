"""Training SC-Depth on 3-frame snippets (layer 3; defines TrainConfig, the settings of a run).

One step, as in the authors' release: DepthNet on the target and on each source frame,
PoseNet in both directions for each source (``T_src_tgt`` and the second pass
``T_tgt_src``), then :func:`~scdepth_mini.losses.snippet_loss` on the normalised images,
one Adam step. Batches are drawn in a fixed order from ``(seed, epoch)``, every
augmentation draw from ``(seed, epoch, item)``, so a run resumed from a checkpoint ends with
the same weights, bit for bit, as one that never stopped.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import torch
from tqdm.auto import tqdm

import scdepth_mini.checkpoint as ckpt
import scdepth_mini.distributed as distributed
import scdepth_mini.validate as validation  # (this module has its own validate())
from scdepth_mini.distributed import resolve_device
from scdepth_mini.averaging import WeightAverage
from scdepth_mini.data import METRIC_DATASET, SCENES, images_to_tensor, normalize
from scdepth_mini.data.scenes import MAX_DEPTH
from scdepth_mini.data.snippets import batch_indices  # noqa: F401 (re-exported: part of the training API)
from scdepth_mini.data.snippets import SnippetDataset, collate, step_batches
from scdepth_mini.data.sources import check_data_options, training_datasets
from scdepth_mini.geometry import as_matrix, inverse_pose
from scdepth_mini.inference import predict_depths
from scdepth_mini.objective import LossConfig, snippet_loss
from scdepth_mini.pose_refine import refine_snippet_poses
from scdepth_mini.metrics import depth_errors
from scdepth_mini.models import DepthNet, PoseNet, depth_to_logit, frames_apart

CHECKPOINT_VERSION = 1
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
        _check_pose_passes("TrainConfig.pose_passes", self.pose_passes)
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


@dataclass(frozen=True)
class TrainResult:
    """depth_net, pose_net (eval mode; the weight average's when ``config.ema`` > 0); history:
    one dict of loss terms per step; validation: list of (step, metrics dict); checkpoint: path
    of the last checkpoint or None."""
    depth_net: DepthNet
    pose_net: PoseNet
    config: TrainConfig
    history: list
    validation: list
    checkpoint: "Path | None"
    seconds: float


def build_networks(cfg: TrainConfig, device: torch.device) -> tuple[DepthNet, PoseNet]:
    """Fresh networks for ``cfg``, initialised from ``cfg.seed`` (DepthNet's disparity biases
    from ``cfg.init_depth`` when it is set)."""
    torch.manual_seed(cfg.seed)
    return (DepthNet(cfg.encoder, num_scales=cfg.loss.num_scales, init_depth=cfg.init_depth,
                     half_res_decoder=cfg.half_res_decoder).to(device),
            PoseNet(cfg.pose_encoder).to(device))


class SnippetModel(torch.nn.Module):
    """Both networks behind one forward (so DDP sees one forward per backward).

    forward(img_tgt (B,3,H,W), imgs_src list of S (B,3,H,W), normalised) → (depth_tgt,
    depths_src, poses, poses_inv): DepthNet on every frame, PoseNet both ways per source
    (poses T_src_tgt (B,6), poses_inv T_tgt_src), each call separate as in the release
    (BatchNorm statistics per frame). ``stack_frames`` (NOT the release's code, the same
    computation): one DepthNet call on the 1+S frames stacked (batch (1+S)·B) and one PoseNet call
    on the pairs stacked (batch 2S·B, or S·B), the BatchNorm layers normalising each frame's slice with
    its own statistics (:func:`~scdepth_mini.models.frames_apart`): the separate calls' outputs,
    gradients and running statistics up to float rounding, from fewer, larger convolutions
    (about 16 % less network time a corridor-recipe step on two CPU threads). ``pose_passes=1``
    (NOT the release): PoseNet runs once per pair, target → source, and poses_inv are the
    inverses of those poses, (B,4,4) (half PoseNet's work; the pose cycle is then 0 up to
    rounding). With ``pose_net=None`` (``pose_source="gt"``) poses and poses_inv are None.
    """

    def __init__(self, depth_net: DepthNet, pose_net: "PoseNet | None", stack_frames: bool = False,
                 pose_passes: int = 2):
        super().__init__()
        validation.flag("stack_frames", stack_frames)
        _check_pose_passes("pose_passes", pose_passes)
        self.depth_net, self.pose_net, self.stack_frames = depth_net, pose_net, stack_frames
        self.pose_passes = pose_passes

    def forward(self, img_tgt, imgs_src):
        if self.stack_frames:
            return self._stacked(img_tgt, list(imgs_src))
        depth_tgt = self.depth_net(img_tgt)
        depths_src = [self.depth_net(src) for src in imgs_src]
        if self.pose_net is None:
            return depth_tgt, depths_src, None, None
        poses = [self.pose_net(img_tgt, src) for src in imgs_src]      # T_src_tgt
        if self.pose_passes == 1:
            return depth_tgt, depths_src, poses, _inverses(poses)
        poses_inv = [self.pose_net(src, img_tgt) for src in imgs_src]  # T_tgt_src (a second pass)
        return depth_tgt, depths_src, poses, poses_inv

    def _stacked(self, img_tgt, imgs_src):
        """forward's outputs from one call of each network on the frames / pairs stacked."""
        B, S = img_tgt.shape[0], len(imgs_src)
        with frames_apart(self.depth_net, 1 + S):
            out = self.depth_net(torch.cat([img_tgt, *imgs_src]))
        if isinstance(out, list):  # scales, each ((1+S)·B,1,h,w) → per frame, its list of scales
            per_scale = [d.split(B) for d in out]
            frames = [[scale[k] for scale in per_scale] for k in range(1 + S)]
        else:
            frames = list(out.split(B))
        if self.pose_net is None:
            return frames[0], frames[1:], None, None
        if self.pose_passes == 1:
            with frames_apart(self.pose_net, S):
                poses = list(self.pose_net(torch.cat([img_tgt] * S), torch.cat(imgs_src)).split(B))
            return frames[0], frames[1:], poses, _inverses(poses)
        with frames_apart(self.pose_net, 2 * S):
            pairs = self.pose_net(torch.cat([img_tgt] * S + imgs_src), torch.cat(imgs_src + [img_tgt] * S)).split(B)
        return frames[0], frames[1:], list(pairs[:S]), list(pairs[S:])


def _inverses(poses: list) -> list:
    """T_tgt_src (B,4,4) of each PoseNet pose T_src_tgt (B,6): the one-pass model's reverse poses."""
    return [inverse_pose(as_matrix(P)) for P in poses]


def _check_pose_passes(name: str, passes) -> None:
    """``passes`` must be the int 1 or 2 (PoseNet passes per pair); else a ValueError naming ``name``."""
    if isinstance(passes, bool) or not isinstance(passes, int) or passes not in (1, 2):
        raise ValueError(f"{name}: expected 1 (one PoseNet pass per pair, the reverse pose its inverse) "
                         f"or 2 (both ways, the release), got {passes!r}")


def build_optimizer(cfg: TrainConfig, depth_net: DepthNet, pose_net: PoseNet) -> torch.optim.Adam:
    """Adam (betas 0.9, 0.999) with two parameter groups: DepthNet at ``cfg.lr``, PoseNet at
    ``cfg.pose_lr`` (``cfg.lr`` when None). PyTorch's fused kernel when every parameter is a
    float on a CPU or CUDA device (Adam's arithmetic in one call instead of several per tensor:
    on two CPU threads 1.8 ms a corridor-recipe step against 15 ms)."""
    pose_lr = cfg.lr if cfg.pose_lr is None else cfg.pose_lr
    groups = [{"params": list(depth_net.parameters()), "lr": cfg.lr},
              {"params": list(pose_net.parameters()), "lr": pose_lr}]
    fused = all(p.device.type in ("cpu", "cuda") and p.dtype.is_floating_point for g in groups for p in g["params"])
    return torch.optim.Adam(groups, lr=cfg.lr, betas=(0.9, 0.999), fused=fused or None)


def snippet_terms(model, batch, cfg: TrainConfig, device, refine: bool = False, floating: bool = True):
    """Eq. 1's terms (:class:`~scdepth_mini.objective.LossTerms`) of a collated batch: images
    normalised, ``model`` (a SnippetModel) run on target and sources, the poses PoseNet's or,
    with ``pose_source="gt"``, the snippets' true T_src_tgt (B,S,4,4), scaled, and its inverse.
    ``refine``: PoseNet's poses refined first (``cfg.pose_refine`` Gauss-Newton steps each on
    every ``cfg.pose_refine_stride``-th pixel, :func:`~scdepth_mini.pose_refine.refine_snippet_poses`).
    ``floating`` False: the loss keeps the floating pixels, and has no ground-contact term, even when
    ``cfg.loss.floating_margin`` is set (before ``cfg.floating_start``)."""
    img_tgt = normalize(batch.img_tgt.to(device))
    srcs = [normalize(batch.imgs_src[:, s].to(device)) for s in range(batch.imgs_src.shape[1])]
    depth_tgt, depths_src, poses, poses_inv = model(img_tgt, srcs)
    if poses is None:
        T = batch.T_src_tgt.clone()
        T[..., :3, 3] /= gt_pose_unit(cfg.scene)
        poses = [T[:, s].to(device) for s in range(len(srcs))]
        poses_inv = [inverse_pose(P) for P in poses]
    elif refine and cfg.pose_refine:
        poses, poses_inv = refine_snippet_poses(img_tgt, srcs, depth_tgt, depths_src, poses, poses_inv,
                                                batch.K.to(device), cfg.pose_refine, cfg.loss.profile,
                                                cfg.pose_refine_stride)
    content = None if batch.content_src is None else [batch.content_src[:, s].to(device) for s in range(len(srcs))]
    loss = cfg.loss if floating else replace(cfg.loss, floating_margin=None, w_contact=0.0)
    return snippet_loss(img_tgt, srcs, depth_tgt, depths_src, poses, poses_inv, batch.K.to(device), loss, content)


def train_step(model, batch, cfg: TrainConfig, optimizer, device, refine: bool = False,
               floating: bool = True) -> dict:
    """One Adam step on a collated batch (PoseNet's poses refined first with ``refine``, floating
    pixels dropped with ``floating``, see
    :func:`snippet_terms`); returns the loss terms as floats."""
    terms = snippet_terms(model, batch, cfg, device, refine, floating)
    optimizer.zero_grad(set_to_none=True)
    terms.total.backward()
    optimizer.step()
    return {k: float(getattr(terms, k).detach()) for k in ("total", "photo", "geometry", "smooth", "pose_cycle", "contact")}


def validate(nets: dict, val, cfg: TrainConfig, device) -> dict:
    """Validation figures of ``nets`` ({"depth_net", "pose_net"}) on ``val``: a rendered
    sequence → :func:`validate_depth`; a SnippetDataset without ground truth (``cfg.data``'s
    val.txt scenes) → Eq. 1's terms averaged over its snippets (``val_total``, ``val_photo``,
    ``val_geometry``, ``val_smooth``; the release's validation without GT), in eval mode, each
    network's mode restored after; None → {}."""
    if val is None:
        return {}
    if not isinstance(val, SnippetDataset):
        return validate_depth(nets["depth_net"], val)
    modes = {name: net.training for name, net in nets.items()}
    model, sums = SnippetModel(nets["depth_net"], nets["pose_net"], cfg.stack_frames, cfg.pose_passes).eval(), {}
    with torch.no_grad():
        for first in range(0, len(val), cfg.batch_size):
            batch = collate([val[i] for i in range(first, min(first + cfg.batch_size, len(val)))])
            terms = snippet_terms(model, batch, cfg, device)
            for k in ("total", "photo", "geometry", "smooth"):
                sums[f"val_{k}"] = sums.get(f"val_{k}", 0.0) + float(getattr(terms, k)) * len(batch.index)
    for name, net in nets.items():
        net.train(modes[name])
    return {k: v / len(val) for k, v in sums.items()}


def validate_depth(depth_net: DepthNet, seq) -> dict:
    """AbsRel, δ1, … (paper protocol, median scaling) of ``depth_net`` on a rendered sequence."""
    pred = predict_depths(depth_net, images_to_tensor(seq.images))
    dataset = METRIC_DATASET[seq.scene]
    err = depth_errors(torch.from_numpy(seq.depths)[:, None], pred, dataset=dataset, protocol="paper")
    return {"abs_rel": err.abs_rel, "sq_rel": err.sq_rel, "rmse": err.rmse, "a1": err.a1}


def train(cfg: TrainConfig, out_dir: "str | Path | None" = None, resume: "str | Path | None" = None,
          progress: bool = True) -> TrainResult:
    """Train DepthNet and PoseNet on the configured synthetic scene.

    ``out_dir``: where checkpoints go (``step_XXXXXX.pt`` and ``last.pt``); ``resume``: a
    checkpoint to continue from (its config must match ``cfg`` except ``steps``). Under
    torchrun each process trains on its slice of every batch; rank 0 validates and saves.
    With ``cfg.pose_source == "gt"`` the warps use the snippets' true poses: PoseNet is not
    run and keeps its initial weights, and DepthNet learns depth in units of
    :func:`gt_pose_unit` metres. With ``cfg.ema`` > 0 the networks' weights are averaged
    after every step (:class:`~scdepth_mini.averaging.WeightAverage`); validation and the
    result use the averaged networks, checkpoints hold both.
    """
    world, device = distributed.setup(resolve_device(cfg.device))
    depth_net, pose_net = build_networks(cfg, device)
    optimizer = build_optimizer(cfg, depth_net, pose_net)
    nets = {"depth_net": depth_net, "pose_net": pose_net}
    average = WeightAverage(nets, cfg.ema) if cfg.ema else None
    start, history, validation = 0, [], []
    if resume is not None:
        start, history, validation = ckpt.restore(resume, cfg, depth_net, pose_net, optimizer, average)
    result = average.nets if average is not None else nets  # the model the run delivers
    model = distributed.wrap(SnippetModel(depth_net, pose_net if cfg.pose_source == "net" else None,
                                               cfg.stack_frames, cfg.pose_passes), world, device)
    data, val = training_datasets(cfg, report=tqdm.write if progress and world.is_main else None)
    out = Path(out_dir) if out_dir is not None and world.is_main else None
    t0, last = time.perf_counter(), None
    bar = tqdm(range(start, cfg.steps), initial=start, total=cfg.steps, disable=not (progress and world.is_main),
               desc="train")
    model.train()
    batches = step_batches(data, cfg.batch_size, cfg.seed, range(start, cfg.steps),
                           lambda items: distributed.shard(items, world), cfg.workers)
    for step, batch in zip(bar, batches):
        terms = train_step(model, batch, cfg, optimizer, device, refine=step >= cfg.pose_refine_start,
                           floating=step >= cfg.floating_start)
        if average is not None:
            average.update(nets)
        history.append(distributed.mean_over_ranks(terms, world, device))
        bar.set_postfix({k: f"{v:.3f}" for k, v in history[-1].items()})
        done = step + 1
        if world.is_main and ((cfg.val_every and done % cfg.val_every == 0) or done == cfg.steps):
            validation.append((done, validate(result, val, cfg, device)))
        if out is not None and ((cfg.checkpoint_every and done % cfg.checkpoint_every == 0) or done == cfg.steps):
            last = ckpt.save(out, cfg, depth_net, pose_net, optimizer, done, history, validation, average)
    distributed.barrier(world)
    model.eval()  # the averaged networks are in eval mode from the start
    return TrainResult(result["depth_net"], result["pose_net"], cfg, history, validation, last,
                       time.perf_counter() - t0)


def load_checkpoint(path, device: str = "cpu", encoder: "str | None" = None):
    """(DepthNet, PoseNet, TrainConfig) in eval mode from a checkpoint file (the averaged
    weights when the run kept a weight average, ``TrainConfig.ema``).

    ``encoder``: the DepthNet encoder the caller expects; a different one is a clear error.
    """
    state = ckpt.read(path)
    cfg = TrainConfig.from_dict(state["config"])
    if encoder is not None and encoder != cfg.encoder:
        raise ValueError(f"checkpoint: {path} holds a DepthNet with encoder {cfg.encoder!r}, "
                         f"not the requested {encoder!r}")
    depth_net = DepthNet(cfg.encoder, num_scales=cfg.loss.num_scales, half_res_decoder=cfg.half_res_decoder)
    pose_net = PoseNet(cfg.pose_encoder)
    depth_weights, pose_weights = ckpt.inference_weights(state)  # the averaged ones when the run kept them
    ckpt.load_weights(depth_net, depth_weights, f"DepthNet({cfg.encoder!r})", path)
    ckpt.load_weights(pose_net, pose_weights, f"PoseNet({cfg.pose_encoder!r})", path)
    return depth_net.to(device).eval(), pose_net.to(device).eval(), cfg
