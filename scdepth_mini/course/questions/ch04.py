"""Chapter 04 — geometry consistency: the depth inconsistency D_diff (Eq. 5), the geometry
consistency term L_G (Eq. 6) and the registration fitness of Table 5 (the library's
:mod:`scdepth_mini.losses` and :mod:`scdepth_mini.metrics.registration`)."""
from __future__ import annotations

import torch

from scdepth_mini import geometry, losses
from scdepth_mini.course.questions.inputs import generator, size, small_pose, uniform
from scdepth_mini.course.registry import question
from scdepth_mini.metrics.registration import registration_metrics


def _depth_pair(g: torch.Generator, b: int, h: int, w: int, dtype=torch.float32) -> tuple:
    """A computed depth (> 0) and a sampled one that is close, off, or 0 (outside the image)."""
    computed = uniform(g, (b, 1, h, w), 0.5, 8.0, dtype)
    sampled = computed * uniform(g, (b, 1, h, w), 0.3, 1.7, dtype)
    outside = uniform(g, (b, 1, h, w)) < 0.15
    return computed, torch.where(outside, torch.zeros_like(sampled), sampled)


def _diff_edge():
    g = generator(41)
    d = uniform(g, (1, 1, 3, 4), 1.0, 5.0)
    d64 = uniform(g, (2, 1, 2, 3), 1.0, 5.0, torch.float64)
    return [{"depth_computed": d, "depth_sampled": d.clone()},  # consistent: 0 everywhere
            {"depth_computed": d, "depth_sampled": torch.zeros_like(d)},  # nothing sampled: 1
            {"depth_computed": d64, "depth_sampled": 3 * d64}]  # float64 stays float64


@question("depth_inconsistency", chapter="04", points=2, reference=losses.depth_inconsistency,
          edge=_diff_edge, rtol=1e-5, atol=1e-6, library=("pair_terms", "self_discovered_mask"),
          hint="Eq. 5 compares the two depths relative to their size, so that scaling both by "
               "the same factor changes nothing; the result must stay in [0, 1], also where "
               "the sampled depth is 0.")
def _diff_cases(seed: int) -> dict:
    g = generator(seed)
    computed, sampled = _depth_pair(g, size(g, 1, 3), size(g, 2, 6), size(g, 2, 7))
    return {"depth_computed": computed, "depth_sampled": sampled}


def _geometry(depth_computed, depth_sampled, valid):
    return losses.masked_mean(losses.depth_inconsistency(depth_computed, depth_sampled), valid)


def _geometry_edge():
    g = generator(43)
    computed, sampled = _depth_pair(g, 2, 3, 4)
    return [{"depth_computed": computed, "depth_sampled": sampled, "valid": torch.zeros(2, 1, 3, 4)},
            {"depth_computed": computed, "depth_sampled": sampled, "valid": torch.ones(2, 1, 3, 4)}]


@question("geometry_consistency_loss", chapter="04", points=2, reference=_geometry, edge=_geometry_edge,
          rtol=1e-5, atol=1e-6, library=("depth_inconsistency", "masked_mean", "grouped_masked_mean", "pair_terms"),
          hint="L_G averages D_diff over the valid pixels only: pixels outside the mask must not "
               "count in the sum nor in the number you divide by. Think about what an image with "
               "no valid pixel should cost; the library never returns NaN.")
def _geometry_cases(seed: int) -> dict:
    g = generator(seed)
    b, h, w = size(g, 1, 3), size(g, 2, 6), size(g, 2, 7)
    computed, sampled = _depth_pair(g, b, h, w)
    valid = (uniform(g, (b, 1, h, w)) < 0.7).float()
    return {"depth_computed": computed, "depth_sampled": sampled, "valid": valid}


def _fitness(source, target, threshold, T):
    result = registration_metrics(source, target, threshold, T)
    return result.fitness, result.inlier_rmse


def _clouds(g: torch.Generator, n: int, noise: float, outliers: float) -> tuple:
    """(source, target, T): source = T⁻¹ · (noisy target points), some of them pushed away."""
    T = geometry.pose_vec_to_mat(small_pose(g, 1, rot=0.1, trans=0.3, dtype=torch.float64))[0]
    target = uniform(g, (n, 3), -1.0, 1.0, torch.float64) + torch.tensor([0.0, 0.0, 3.0], dtype=torch.float64)
    moved = target + uniform(g, (n, 3), -noise, noise, torch.float64)
    far = uniform(g, (n, 1)) < outliers
    moved = moved + far.double() * uniform(g, (n, 3), 0.3, 0.6, torch.float64)
    inv = geometry.inverse_pose(T[None])[0]
    source = moved @ inv[:3, :3].T + inv[:3, 3]
    return source, target, T


def _fitness_edge():
    source, target, T = _clouds(generator(45), 30, 0.01, 0.0)
    return [{"source": target, "target": target, "threshold": 0.05, "T": torch.eye(4, dtype=torch.float64)},
            {"source": source + 5.0, "target": target, "threshold": 0.05, "T": T}]  # no inlier: (0, 0)


@question("registration_fitness", chapter="04", points=2, reference=_fitness, edge=_fitness_edge,
          rtol=1e-6, atol=1e-9, library=("registration_metrics", "depth_consistency"),
          hint="move the source points by T first; every moved source point looks for its one "
               "nearest target point, and only those closer than the threshold count (strictly). "
               "Fitness divides by the number of source points, the RMSE by the number of inliers.")
def _fitness_cases(seed: int) -> dict:
    g = generator(seed)
    n = size(g, 20, 120)
    noise = float(uniform(g, (1,), 0.005, 0.04))
    source, target, T = _clouds(g, n, noise, float(uniform(g, (1,), 0.0, 0.4)))
    return {"source": source, "target": target, "threshold": float(uniform(g, (1,), 0.02, 0.08)), "T": T}
