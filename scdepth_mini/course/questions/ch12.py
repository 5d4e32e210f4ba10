"""Chapter 12 — dense TSDF fusion: the world coordinates of the voxel centres, and one frame's
update of the truncated signed distances and weights (the library's
:class:`scdepth_mini.fusion.tsdf.TSDFVolume`, without colour)."""
from __future__ import annotations

import numpy as np
import torch

from scdepth_mini import geometry
from scdepth_mini.course.questions.inputs import generator, intrinsics, size, uniform
from scdepth_mini.course.registry import question
from scdepth_mini.fusion.tsdf import TSDFVolume

F64 = torch.float64
TIE = 1e-6  # pixels / metres: a voxel this close to a rounding or truncation boundary may go either way


def _centres(origin, shape, voxel_size):
    """(nx,ny,nz,3) centres ``origin + (idx + 0.5)·voxel`` (TSDFVolume's module docstring;
    the library computes them inside ``_integrate_block`` and has no public function)."""
    vol = TSDFVolume(np.asarray(origin), shape, voxel_size, color=False)
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in vol.shape], indexing="ij"), -1)
    return torch.from_numpy(vol.origin + (idx + 0.5) * vol.voxel_size)


def _centres_edge():
    return [{"origin": torch.zeros(3, dtype=F64), "shape": (2, 2, 2), "voxel_size": 1.0},
            {"origin": torch.tensor([-1.0, 2.0, 0.5], dtype=F64), "shape": (2, 5, 3), "voxel_size": 0.25}]


@question("voxel_centres", chapter="12", points=1, reference=_centres, edge=_centres_edge,
          rtol=1e-9, atol=1e-12,
          hint="index (i, j, k) runs along world x, y, z in that order; a voxel's position is "
               "its centre, not its corner.")
def _centres_cases(seed: int) -> dict:
    g = generator(seed)
    shape = (size(g, 2, 5), size(g, 2, 5), size(g, 2, 5))
    return {"origin": uniform(g, (3,), -3.0, 3.0, F64), "shape": shape,
            "voxel_size": float(uniform(g, (1,), 0.05, 0.5, F64))}


def _update(tsdf, weight, origin, voxel_size, depth, K, T_w_c, trunc):
    """TSDFVolume.integrate on a colourless volume holding ``tsdf`` and ``weight`` (float32 inside)."""
    vol = TSDFVolume(np.asarray(origin), tuple(tsdf.shape), voxel_size, trunc=trunc, color=False)
    vol.tsdf[...] = np.asarray(tsdf)
    vol.weight[...] = np.asarray(weight)
    vol.integrate(np.asarray(depth), None, np.asarray(K), np.asarray(T_w_c))
    return torch.from_numpy(vol.tsdf).double(), torch.from_numpy(vol.weight).double()


def _update_ignore(tsdf, weight, origin, voxel_size, depth, K, T_w_c, trunc):
    """(nx,ny,nz) True where a voxel projects within TIE of a pixel's edge or lies within
    TIE of the truncation limit: rounding may decide those either way."""
    pts = _centres(origin, tuple(tsdf.shape), voxel_size).reshape(-1, 3)
    T_c_w = torch.linalg.inv(T_w_c)
    p_c = pts @ T_c_w[:3, :3].T + T_c_w[:3, 3]
    z = p_c[:, 2].clamp(min=1e-9)
    uv = (p_c[:, :2] / z[:, None]) @ K[:2, :2].T + K[:2, 2]
    frac = (uv + 0.5) - torch.floor(uv + 0.5)
    edge = ((frac < TIE) | (frac > 1 - TIE)).any(1)
    h, w = depth.shape
    col, row = torch.floor(uv + 0.5).long().unbind(1)
    inside = (col >= 0) & (col < w) & (row >= 0) & (row < h) & (p_c[:, 2] > 0)
    sdf = torch.zeros_like(z)
    sdf[inside] = depth[row[inside], col[inside]] - p_c[inside, 2]
    near = inside & ((sdf + trunc).abs() < TIE)
    return (edge | near).reshape(tsdf.shape).numpy()


def _view(g: torch.Generator, shape, voxel: float, holes: float = 0.2) -> dict:
    """A small volume in front of a camera, a depth map through it and a previous state."""
    h, w = size(g, 5, 9), size(g, 6, 12)
    origin = torch.tensor([-0.5 * shape[0] * voxel, -0.5 * shape[1] * voxel, 1.5], dtype=F64)
    origin = origin + uniform(g, (3,), -0.1, 0.1, F64)
    far = 1.5 + shape[2] * voxel
    depth = uniform(g, (h, w), 1.5 + 0.2 * (far - 1.5), far, F64).float().double()  # float32 values
    depth = torch.where(uniform(g, (h, w), 0, 1, F64) < holes, torch.zeros_like(depth), depth)
    weight = torch.randint(0, 4, shape, generator=g).to(F64)
    tsdf = torch.where(weight > 0, uniform(g, shape, -1.0, 1.0, F64).float().double(), torch.ones(shape, dtype=F64))
    T_w_c = geometry.pose_vec_to_mat(torch.cat([uniform(g, (1, 3), -0.2, 0.2, F64),
                                                uniform(g, (1, 3), -0.1, 0.1, F64)], 1))[0]
    return {"tsdf": tsdf, "weight": weight, "origin": origin, "voxel_size": voxel, "depth": depth,
            "K": intrinsics(g, 1, h, w, F64)[0] @ torch.diag(torch.tensor([0.5, 0.5, 1.0], dtype=F64)),
            "T_w_c": T_w_c, "trunc": 2.5 * voxel}


def _update_edge():
    fresh = _view(generator(131), (5, 4, 6), 0.2)
    fresh["tsdf"], fresh["weight"] = torch.ones(5, 4, 6, dtype=F64), torch.zeros(5, 4, 6, dtype=F64)
    blind = _view(generator(132), (4, 4, 4), 0.2)
    blind["depth"] = torch.zeros_like(blind["depth"])  # no measurement: nothing changes
    around = _view(generator(133), (6, 6, 6), 0.3)
    around["origin"] = torch.full((3,), -0.9, dtype=F64)  # the camera sits inside the volume
    return [fresh, blind, around]


@question("tsdf_update", chapter="12", points=4, reference=_update, ignore=_update_ignore,
          edge=_update_edge, rtol=1e-5, atol=1e-5,
          library=("TSDFVolume", "integrate", "_integrate_block", "fuse", "backproject"),
          hint="bring every voxel centre into the camera (you are given camera-to-world), read "
               "the nearest pixel, and update only voxels in front of the camera whose pixel "
               "has a measurement and that are not too far behind the surface; the new value "
               "is averaged with the old one by weight.")
def _update_cases(seed: int) -> dict:
    g = generator(seed)
    shape = (size(g, 3, 7), size(g, 3, 7), size(g, 3, 8))
    return _view(g, shape, float(uniform(g, (1,), 0.1, 0.3, F64)))
