"""Chapter 08 — the full objective: the masked mean with the release's minimum-count guard,
the same per group of a batch, and Eq. 1 over a 3-frame snippet from its four directed
pairs (the library's :mod:`scdepth_mini.losses` and :mod:`scdepth_mini.objective`)."""
from __future__ import annotations

import torch

from scdepth_mini import geometry, losses, objective
from scdepth_mini.course.questions.inputs import generator, intrinsics, size, small_pose, uniform
from scdepth_mini.course.registry import question

MEAN_NAMES = ("masked_mean", "grouped_masked_mean", "pair_terms", "snippet_loss")


def _map_and_mask(g: torch.Generator, b: int, soft: bool = False) -> tuple:
    c, h, w = size(g, 1, 3), size(g, 2, 6), size(g, 2, 7)
    mask = (uniform(g, (b, 1, h, w)) < 0.6).float()
    if soft:
        mask = mask * uniform(g, (b, 1, h, w))
    return uniform(g, (b, c, h, w)), mask


def _masked_mean_edge():
    x, mask = torch.ones(1, 3, 2, 2), torch.tensor([[[[1.0, 1.0], [0.0, 0.0]]]])
    soft_x, soft = _map_and_mask(generator(81), 2, soft=True)
    return [{"x": x, "mask": mask, "min_count": 6.0},  # 2 pixels × 3 channels: not more than 6 → 0
            {"x": x, "mask": mask, "min_count": 5.0},  # … more than 5 → the mean
            {"x": x, "mask": torch.zeros(1, 1, 2, 2), "min_count": 0.0},  # nothing kept → 0, not NaN
            {"x": soft_x, "mask": soft, "min_count": 0.0}]  # soft weights


@question("masked_mean", chapter="08", points=2, reference=losses.masked_mean, edge=_masked_mean_edge,
          rtol=1e-5, atol=1e-7, library=MEAN_NAMES,
          hint="the mask has one channel and x has C: count every kept pixel once per channel of x. "
               "The guard compares that count with min_count strictly, and a guarded (or empty) "
               "mean is exactly 0, never NaN.")
def _masked_mean_cases(seed: int) -> dict:
    g = generator(seed)
    x, mask = _map_and_mask(g, size(g, 1, 3))
    count = float(mask.sum()) * x.shape[1]
    return {"x": x, "mask": mask, "min_count": float(int(uniform(g, (1,), 0.0, 1.5) * count))}


def _grouped_edge():
    x, mask = _map_and_mask(generator(83), 4)
    mask[2:] = 0.0  # the second of two groups keeps nothing
    return [{"x": x, "mask": mask, "groups": 2, "min_count": 0.0},
            {"x": x, "mask": mask, "groups": 1, "min_count": 0.0},
            {"x": x, "mask": mask, "groups": 4, "min_count": 3.0}]


@question("grouped_masked_mean", chapter="08", points=1, reference=losses.grouped_masked_mean,
          edge=_grouped_edge, rtol=1e-5, atol=1e-7, library=MEAN_NAMES,
          hint="split the batch into equal consecutive slices (the first B/groups rows, then the "
               "next …) and apply the same guarded masked mean to each slice on its own.")
def _grouped_cases(seed: int) -> dict:
    g = generator(seed)
    groups = (1, 2, 4)[size(g, 0, 2)]
    x, mask = _map_and_mask(g, groups * size(g, 1, 2))
    count = float(mask.sum()) * x.shape[1] / groups
    return {"x": x, "mask": mask, "groups": groups, "min_count": float(int(uniform(g, (1,), 0.0, 1.2) * count))}


def _snippet(img_tgt, imgs_src, depth_tgt, depths_src, T_src_tgt, T_tgt_src, K, w_photo, w_smooth, w_geometry):
    cfg = objective.LossConfig(w_photo=w_photo, w_smooth=w_smooth, w_geometry=w_geometry)
    terms = objective.snippet_loss(img_tgt, imgs_src, depth_tgt, depths_src, T_src_tgt, T_tgt_src, K, cfg)
    return terms.total, terms.photo, terms.geometry, terms.smooth


def _snippet_inputs(g: torch.Generator, n_src: int) -> dict:
    b, h, w = size(g, 1, 2), size(g, 5, 8), size(g, 6, 10)
    poses = [geometry.pose_vec_to_mat(small_pose(g, b, rot=0.03, trans=0.15)) for _ in range(n_src)]
    back = [geometry.inverse_pose(T) @ geometry.pose_vec_to_mat(small_pose(g, b, rot=0.005, trans=0.02))
            for T in poses]  # the second PoseNet pass: nearly, not exactly, the inverse
    return {"img_tgt": uniform(g, (b, 3, h, w)), "imgs_src": [uniform(g, (b, 3, h, w)) for _ in range(n_src)],
            "depth_tgt": uniform(g, (b, 1, h, w), 1.0, 4.0),
            "depths_src": [uniform(g, (b, 1, h, w), 1.0, 4.0) for _ in range(n_src)],
            "T_src_tgt": poses, "T_tgt_src": back, "K": intrinsics(g, b, h, w)}


def _snippet_edge():
    one = _snippet_inputs(generator(85), 1)  # a single source frame: two directed pairs
    return [{**one, "w_photo": 1.0, "w_smooth": 0.1, "w_geometry": 0.5},
            {**_snippet_inputs(generator(86), 2), "w_photo": 0.0, "w_smooth": 0.0, "w_geometry": 1.0}]


@question("snippet_loss", chapter="08", points=3, reference=_snippet, edge=_snippet_edge,
          rtol=1e-4, atol=1e-6, library=("LossTerms", "_scales", "masked_mean", "grouped_masked_mean"),
          hint="every source frame gives two directed pairs (target from source, and source from "
               "target with the other pose); the release adds the pairs' values, it does not "
               "average them. Smoothness runs over every frame's depth with its own image, and "
               "the weights multiply the three sums at the very end.")
def _snippet_cases(seed: int) -> dict:
    g = generator(seed)
    weights = uniform(g, (3,), 0.0, 1.5).tolist()
    return {**_snippet_inputs(g, 2), "w_photo": weights[0], "w_smooth": weights[1], "w_geometry": weights[2]}
