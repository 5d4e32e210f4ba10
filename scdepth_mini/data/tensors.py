"""From arrays to the tensors the losses and networks take (layer 1, data/).

Images enter the library as uint8 (N,H,W,3) and become float (N,3,H,W) in [0, 1]; the
authors' recipe then feeds ``normalize(img) = (img − 0.45) / 0.225`` to both networks AND
every loss term (REFERENCE_FACTS §1), which is why the book keeps the two apart.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from scdepth_mini.geometry import inverse_pose

MEAN, STD = 0.45, 0.225


def normalize(img: torch.Tensor) -> torch.Tensor:
    """(…,3,H,W) in [0, 1] → the release's normalised colours ``(img − 0.45) / 0.225``."""
    return (img - MEAN) / STD


def denormalize(img: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`normalize`: back to [0, 1] colours (…,3,H,W)."""
    return img * STD + MEAN


def images_to_tensor(images: np.ndarray) -> torch.Tensor:
    """uint8 (N,H,W,3) or (H,W,3) RGB → float32 (N,3,H,W) or (3,H,W) in [0, 1]."""
    images = np.asarray(images)
    if images.dtype != np.uint8 or images.ndim not in (3, 4) or images.shape[-1] != 3:
        raise ValueError(f"images: expected uint8 (N,H,W,3) or (H,W,3), got {images.dtype} {images.shape}")
    t = torch.from_numpy(np.ascontiguousarray(images)).float() / 255
    return t.movedim(-1, -3)


@dataclass(frozen=True)
class SequenceTensors:
    """A rendered :class:`~scdepth_mini.data.Sequence` as float32 tensors.

    img (N,3,H,W) in [0, 1]; depth (N,1,H,W) metres; T_w_c (N,4,4) float64 camera-to-world;
    K (3,3); motion (N,1,H,W) float, 1 on independently moving objects.
    """
    img: torch.Tensor
    depth: torch.Tensor
    T_w_c: torch.Tensor
    K: torch.Tensor
    motion: torch.Tensor

    def relative_pose(self, src: int, tgt: int) -> torch.Tensor:
        """Ground-truth ``T_src_tgt`` (1,4,4) = inverse(T_w_src) @ T_w_tgt, float32.

        Computed in float64 and rounded to float32 once (a static camera gives I to ~1e-18).
        """
        return (inverse_pose(self.T_w_c[src:src + 1]) @ self.T_w_c[tgt:tgt + 1]).float()


def sequence_tensors(seq) -> SequenceTensors:
    """Convert a rendered Sequence (numpy arrays) into :class:`SequenceTensors`."""
    return SequenceTensors(
        img=images_to_tensor(seq.images),
        depth=torch.from_numpy(np.ascontiguousarray(seq.depths, dtype=np.float32))[:, None],
        T_w_c=torch.from_numpy(np.asarray(seq.T_w_c, dtype=np.float64)),
        K=torch.from_numpy(np.asarray(seq.K, dtype=np.float64)).float(),
        motion=torch.from_numpy(np.asarray(seq.motion_masks)).float()[:, None],
    )
