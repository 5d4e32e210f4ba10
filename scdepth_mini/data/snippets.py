"""3-frame training snippets and the authors' augmentation (layer 1, data/).

A snippet is ``[I_{t-k}, I_t, I_{t+k}]``: the middle frame is the target, its neighbours at
±k are the sources (SC-Depth §3.1). Augmentation follows the release (REFERENCE_FACTS §5):
a horizontal flip with p = 0.5 of all frames together, then a random up-scale
``x_s, y_s ~ U(1, 1.15)`` and a random crop back to H×W, with K updated to match. The two
profiles differ only in how K follows: ``clean`` is exact for pixel centres at integers
(flip ``cx' = W − 1 − cx``; resize ``c' = (c + 0.5)·s − 0.5`` with the realised ratio
``s = new_size / size``); ``official`` keeps the release's ``cx' = W − cx`` and ``K[0] *= x_s``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import torch

from scdepth_mini import geometry, validate
from scdepth_mini.data.rectify import ROTATION_SOURCES, derotate, derotate_valid, derotated_poses, source_rotations
from scdepth_mini.data.tensors import images_to_tensor

MIRROR = torch.diag(torch.tensor([-1.0, 1.0, 1.0, 1.0], dtype=torch.float64))


@dataclass(frozen=True)
class Snippet:
    """One training sample (no batch dimension; a DataLoader stacks them).

    img_tgt (3,H,W) and imgs_src (S,3,H,W) float32 in [0, 1]; K (3,3) float32 pixels;
    depth_tgt (1,H,W) ground-truth z-depth or None; T_src_tgt (S,4,4) ground-truth target →
    source poses (float32) or None; index: the target frame's index in its video; video: which
    video of the dataset it came from; content_src (S,1,H,W) float32, 1 where a source holds
    picture content (0 on a weakly rectified source's black border), or None (all content).
    """
    img_tgt: torch.Tensor
    imgs_src: torch.Tensor
    K: torch.Tensor
    depth_tgt: "torch.Tensor | None"
    T_src_tgt: "torch.Tensor | None"
    index: int
    video: int = 0
    content_src: "torch.Tensor | None" = None


def augment(frames: np.ndarray, K: np.ndarray, rng: np.random.Generator, profile: str = "clean",
            depth: "np.ndarray | None" = None, max_scale: float = 1.15):
    """Flip / scale / crop a stack of frames together, updating K (the release's recipe).

    Args: frames (F,H,W,3) uint8; K (3,3); rng; profile "clean" | "official";
        depth (H,W) optional ground truth, resampled with nearest neighbours.
    Returns: (frames (F,H,W,3), K (3,3) float64, depth or None, flipped: bool).
    """
    validate.choice("profile", profile, geometry.PROFILES)
    n, h, w, _ = frames.shape
    K = torch.from_numpy(np.asarray(K, dtype=np.float64))
    flipped = bool(rng.random() < 0.5)
    if flipped:
        frames, K = frames[:, :, ::-1], geometry.flip_intrinsics(K, w, profile)
        depth = None if depth is None else depth[:, ::-1]
    xs, ys = rng.uniform(1, max_scale, size=2)
    nh, nw = int(h * ys), int(w * xs)
    frames = np.stack([cv2.resize(np.ascontiguousarray(f), (nw, nh), interpolation=cv2.INTER_LINEAR) for f in frames])
    if depth is not None:
        depth = cv2.resize(np.ascontiguousarray(depth), (nw, nh), interpolation=cv2.INTER_NEAREST)
    sx, sy = (nw / w, nh / h) if profile == "clean" else (xs, ys)
    K = geometry.scale_intrinsics(K, sx, sy, profile)
    top, left = int(rng.integers(0, nh - h + 1)), int(rng.integers(0, nw - w + 1))
    frames = frames[:, top:top + h, left:left + w]
    depth = None if depth is None else depth[top:top + h, left:left + w]
    return np.ascontiguousarray(frames), geometry.crop_intrinsics(K, left, top).numpy(), depth, flipped


class SnippetDataset(torch.utils.data.Dataset):
    """3-frame snippets from one or several videos: rendered :class:`~scdepth_mini.data.Sequence`
    objects, :class:`~scdepth_mini.data.VideoFrames`, or anything with ``images`` (N,H,W,3)
    uint8, ``K`` (3,3) and optionally ``depths`` (N,H,W) and ``T_w_c`` (N,4,4).

    Args: sequence: a video or a list of videos (snippets never cross videos);
        offset k (sources at t ± k); augment: apply :func:`augment`;
        profile: how K follows the augmentation; seed: augmentation randomness (item i of
        epoch e always gets the same draw, so runs are reproducible whatever the workers);
        rectify: None, "orb" or "gt": weak rectification (the paper's Table 4 "WR") —
        each source is derotated towards the target before augmentation (rotation
        estimated from ORB matches, or the ground truth), and ``T_src_tgt`` becomes the
        remaining motion. Each pair's rotation is computed once and kept (3×3 numbers,
        not the derotated frames: a dataset on disk stays on disk).
    """

    def __init__(self, sequence, offset: int = 1, augment: bool = False, profile: str = "clean", seed: int = 0,
                 rectify: "str | None" = None):
        videos = list(sequence) if isinstance(sequence, (list, tuple)) else [sequence]
        if not isinstance(offset, int) or offset < 1:
            raise ValueError(f"offset: expected an int ≥ 1, got {offset!r}")
        if not videos:
            raise ValueError("sequence: expected a video or a non-empty list of videos, got an empty list")
        validate.choice("profile", profile, geometry.PROFILES)
        validate.choice("rectify", rectify, (None, *ROTATION_SOURCES))
        for v, video in enumerate(videos):
            n, where = len(video.images), "sequence" if len(videos) == 1 else f"sequence[{v}]"
            if n < 2 * offset + 1:
                raise ValueError(f"{where}: expected at least {2 * offset + 1} frames for offset {offset}, got {n}")
            if rectify == "gt" and getattr(video, "T_w_c", None) is None:
                raise ValueError(f"rectify: 'gt' needs {where}.T_w_c (ground-truth poses); it has none, use 'orb'")
        self.videos, self.offset, self.augment, self.profile, self.seed = videos, offset, augment, profile, seed
        self.rectify, self._rotations = rectify, {}
        self.epoch = 0
        self.indices = [(v, t) for v, video in enumerate(videos) for t in range(offset, len(video.images) - offset)]

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, i: int) -> Snippet:
        v, t = self.indices[i]
        video = self.videos[v]
        srcs, R, content = self._sources(v, t)
        frames = np.concatenate([np.asarray(video.images[t])[None], srcs])
        if content is not None:  # the content masks ride along as white/black frames through the augmentation
            frames = np.concatenate([frames, content])
        depths = getattr(video, "depths", None)
        depth = None if depths is None else np.asarray(depths[t], dtype=np.float32)
        K, flipped = np.asarray(video.K, dtype=np.float64), False
        if self.augment:
            rng = np.random.default_rng([self.seed, self.epoch, i])
            frames, K, depth, flipped = augment(frames, K, rng, self.profile, depth)
        n_src = len(srcs)
        content = None if content is None else torch.from_numpy(frames[1 + n_src:, None, :, :, 0] == 255).float()
        imgs = images_to_tensor(frames[:1 + n_src])
        return Snippet(imgs[0], imgs[1:], torch.from_numpy(K).float(),
                       None if depth is None else torch.from_numpy(np.ascontiguousarray(depth))[None],
                       self._poses(video, t, flipped, R), t, v, content)

    def _sources(self, v: int, t: int) -> tuple:
        """Source frames (2,H,W,3) uint8 of target t of video v, derotated when rectifying; the
        R (2,3,3) used and content (2,H,W,3) uint8, 255 where each derotated source saw its
        image and 0 on its black border (both None when not rectifying). R is kept per pair."""
        video, pair = self.videos[v], (t - self.offset, t + self.offset)
        if self.rectify is None:
            return np.stack([video.images[s] for s in pair]), None, None
        if (v, t) not in self._rotations:  # ORB + essential matrix once per pair; the warps each time
            self._rotations[v, t] = source_rotations(video, t, pair, self.rectify)
        R, K = self._rotations[v, t], np.asarray(video.K, dtype=np.float64)
        imgs = np.stack([derotate(video.images[s], K, r) for s, r in zip(pair, R)])
        content = np.stack([derotate_valid(imgs.shape[1:], K, r) for r in R]).astype(np.uint8) * 255
        return imgs, R, np.repeat(content[..., None], 3, -1)

    def _poses(self, video, t: int, flipped: bool, R: "np.ndarray | None" = None) -> "torch.Tensor | None":
        """Ground-truth T_src_tgt (2,4,4) (the motion left after derotation by R, if any); a
        flip mirrors the scene: T' = M T M, M = diag(-1,1,1,1)."""
        T_w_c = getattr(video, "T_w_c", None)
        if T_w_c is None:
            return None
        T = torch.from_numpy(np.asarray(T_w_c, dtype=np.float64))
        k = self.offset
        rel = torch.stack([geometry.inverse_pose(T[s:s + 1])[0] @ T[t] for s in (t - k, t + k)])
        rel = rel if R is None else derotated_poses(rel, torch.from_numpy(R))
        return (MIRROR @ rel @ MIRROR if flipped else rel).float()


def collate(items: list[Snippet]) -> Snippet:
    """Stack snippets into a batch: img_tgt (B,3,H,W), imgs_src (B,S,3,H,W), K (B,3,3), …"""
    def stack(name):
        values = [getattr(s, name) for s in items]
        return None if any(v is None for v in values) else torch.stack(values)
    return Snippet(stack("img_tgt"), stack("imgs_src"), stack("K"), stack("depth_tgt"),
                   stack("T_src_tgt"), torch.tensor([s.index for s in items]), torch.tensor([s.video for s in items]),
                   stack("content_src"))


def batch_indices(n: int, batch_size: int, seed: int, step: int) -> list[int]:
    """Item indices of optimiser step ``step``: a permutation per epoch from (seed, epoch)."""
    per_epoch = max(n // batch_size, 1)
    epoch, k = divmod(step, per_epoch)
    order = torch.randperm(n, generator=torch.Generator().manual_seed(seed * 100_003 + epoch)).tolist()
    order = (order * math.ceil(batch_size / n)) if n < batch_size else order
    return order[k * batch_size:(k + 1) * batch_size]


class _Keyed(torch.utils.data.Dataset):
    """``data``'s items by (epoch, index): the epoch is set first, so a worker process draws
    the augmentation the main process would have drawn."""

    def __init__(self, data: SnippetDataset):
        self.data = data

    def __len__(self) -> int:
        return len(self.data)

    def __getitem__(self, key) -> Snippet:
        self.data.epoch, i = key
        return self.data[i]


def step_batches(data: SnippetDataset, batch_size: int, seed: int, steps: range, shard=None, workers: int = 0):
    """Collated batches for the optimiser steps ``steps``, in order: step s holds the items
    ``batch_indices(len(data), batch_size, seed, s)`` (``shard`` of them under DDP) with the
    augmentation of epoch s // (len(data) // batch_size). With ``workers`` > 0, that many
    processes read and augment them ahead of the training step (torch's DataLoader): the same
    batches, bit for bit."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise ValueError(f"workers: expected an int ≥ 0 (0: load in this process), got {workers!r}")
    per_epoch, shard = max(len(data) // batch_size, 1), shard or (lambda items: items)
    keys = ([(s // per_epoch, i) for i in shard(batch_indices(len(data), batch_size, seed, s))] for s in steps)
    return iter(torch.utils.data.DataLoader(_Keyed(data), batch_sampler=keys, collate_fn=collate, num_workers=workers))
