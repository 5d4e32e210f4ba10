"""Training SC-Depth on 3-frame snippets (layer 3; its settings, TrainConfig, in train_config).

One step, as in the authors' release: DepthNet on the target and on each source frame,
PoseNet in both directions for each source (``T_src_tgt`` and the second pass
``T_tgt_src``), then :func:`~scdepth_mini.losses.snippet_loss` on the normalised images,
one Adam step. Batches are drawn in a fixed order from ``(seed, epoch)``, every
augmentation draw from ``(seed, epoch, item)``, so a run resumed from a checkpoint ends with
the same weights, bit for bit, as one that never stopped.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import torch
from tqdm.auto import tqdm

import scdepth_mini.checkpoint as ckpt
import scdepth_mini.distributed as distributed
import scdepth_mini.validate as validation  # (this module has its own validate())
from scdepth_mini.distributed import resolve_device
from scdepth_mini.averaging import WeightAverage
from scdepth_mini.data import METRIC_DATASET, images_to_tensor, normalize
from scdepth_mini.data.snippets import batch_indices  # noqa: F401 (re-exported: part of the training API)
from scdepth_mini.data.snippets import SnippetDataset, collate, step_batches
from scdepth_mini.data.sources import training_datasets
from scdepth_mini.geometry import as_matrix, inverse_pose
from scdepth_mini.inference import predict_depths
from scdepth_mini.objective import snippet_loss
from scdepth_mini.pose_refine import refine_snippet_poses
from scdepth_mini.metrics import depth_errors
from scdepth_mini.models import DepthNet, PoseNet, frames_apart
from scdepth_mini.train_config import POSE_SOURCES, PRESETS, gt_pose_unit  # noqa: F401 (re-exported)
from scdepth_mini.train_config import TrainConfig, check_pose_passes

CHECKPOINT_VERSION = 1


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
        check_pose_passes("pose_passes", pose_passes)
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


def snippet_terms(model, batch, cfg: TrainConfig, device, refine: bool = False, floating: bool = True,
                  late: bool = False):
    """Eq. 1's terms (:class:`~scdepth_mini.objective.LossTerms`) of a collated batch: images
    normalised, ``model`` (a SnippetModel) run on target and sources, the poses PoseNet's or,
    with ``pose_source="gt"``, the snippets' true T_src_tgt (B,S,4,4), scaled, and its inverse.
    ``refine``: PoseNet's poses refined first (``cfg.pose_refine`` Gauss-Newton steps each on
    every ``cfg.pose_refine_stride``-th pixel, :func:`~scdepth_mini.pose_refine.refine_snippet_poses`).
    ``floating`` False: the loss keeps the floating pixels, and has no ground-contact term, even when
    ``cfg.loss.floating_margin`` is set (before ``cfg.floating_start``). ``late``: Eq. 2's SSIM
    weight is ``cfg.late_ssim_weight`` (from ``cfg.late_ssim_start`` on; 0: the clamped L1 alone)."""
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
    loss = replace(loss, ssim_weight=float(cfg.late_ssim_weight)) if late else loss
    return snippet_loss(img_tgt, srcs, depth_tgt, depths_src, poses, poses_inv, batch.K.to(device), loss, content)


def train_step(model, batch, cfg: TrainConfig, optimizer, device, refine: bool = False,
               floating: bool = True, late: bool = False) -> dict:
    """One Adam step on a collated batch (PoseNet's poses refined first with ``refine``, floating
    pixels dropped with ``floating``, SSIM weighed ``cfg.late_ssim_weight`` with ``late``, see
    :func:`snippet_terms`); returns the loss terms as floats."""
    terms = snippet_terms(model, batch, cfg, device, refine, floating, late)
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
                           floating=step >= cfg.floating_start,
                           late=cfg.late_ssim_start is not None and step >= cfg.late_ssim_start)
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
