"""masks.py: the self-discovered mask finds moving objects, the auto-mask static cameras."""
import pytest
import torch

from scdepth_mini import LossConfig, auto_mask, pair_terms, self_discovered_mask
from scdepth_mini.data import render_sequence, sequence_tensors


def gt_pair(seq, i, j, cfg=LossConfig()):
    """Pair terms of target i ← source j with ground-truth depth and pose."""
    st = sequence_tensors(seq)
    return pair_terms(st.img[i:i + 1], st.img[j:j + 1], st.depth[i:i + 1], st.depth[j:j + 1],
                      st.relative_pose(src=j, tgt=i), st.K, cfg)


def test_self_mask_formula():
    d = torch.rand(2, 1, 3, 4)
    assert torch.equal(self_discovered_mask(d), 1 - d)


def test_moving_object_lights_up_in_one_minus_self_mask():
    seq = render_sequence("room", 8, 96, 128, seed=1, num_moving=2, speed=0.05)
    moving_hits, static_hits = [], []
    for i in range(1, 7):
        terms = gt_pair(seq, i, i + 1)
        inconsistency = (1 - terms.self_mask)[0, 0] * terms.warp.valid[0, 0]
        moving = torch.from_numpy(seq.motion_masks[i])
        if moving.sum() > 30:
            moving_hits.append(inconsistency[moving].mean())
            static_hits.append(inconsistency[~moving].mean())
    assert moving_hits, "the moving objects should be in view"
    moving_mean, static_mean = torch.stack(moving_hits).mean(), torch.stack(static_hits).mean()
    assert moving_mean > 5 * static_mean, (moving_mean, static_mean)
    assert static_mean < 0.01


def test_static_camera_span_is_removed_by_auto_mask():
    seq = render_sequence("corridor", 6, 64, 208, seed=0, num_moving=0, static_spans=[(2, 5)])
    assert (seq.T_w_c[2] == seq.T_w_c[3]).all()
    still = gt_pair(seq, 3, 2)
    assert still.auto_mask.sum() == 0 and still.mask.sum() == 0
    assert still.photo == 0 and still.geometry == 0  # nothing left to average over
    moving = gt_pair(seq, 1, 0)
    assert moving.auto_mask.mean() > 0.5  # with camera motion the warp explains most pixels


def test_auto_mask_rule():
    tgt = torch.zeros(1, 3, 1, 3)
    src = torch.tensor([0.0, 0.5, 2.0]).expand(1, 3, 1, 3)
    warped = torch.tensor([0.0, 0.1, 1.5]).expand(1, 3, 1, 3)
    # warp errors clamp(|0-w|,0,1) = 0, 0.1, 1.0 vs identity errors 0, 0.5, 2.0 (not clamped)
    assert auto_mask(tgt, src, warped).flatten().tolist() == [0.0, 1.0, 1.0]


def test_auto_mask_bad_input():
    with pytest.raises(ValueError, match=r"img_warped: expected shape \(1,3,4,4\)"):
        auto_mask(torch.rand(1, 3, 4, 4), torch.rand(1, 3, 4, 4), torch.rand(1, 3, 4, 5))
