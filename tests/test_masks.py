"""masks.py: the self-discovered mask finds moving objects, the auto-mask static cameras; the floating
mask and the ground-contact term (losses.ground_contact_loss) find floating pixels and set them back on the ground."""
import math

import pytest
import torch

from scdepth_mini import LossConfig, auto_mask, floating_mask, ground_contact_loss, pair_terms, self_discovered_mask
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


# The floating mask (NOT in the paper): a ground plane 1.5 m below an upright camera, an upright far
# wall at 40 m above it, and a box standing on the ground (its face upright, so one depth) — or the
# same box pulled towards the camera, as the loss pulls an oncoming car.
FOCAL, CY, CAMERA_HEIGHT, WALL = 20.0, 15.5, 1.5, 40.0
K_FLOAT = torch.tensor([[FOCAL, 0.0, 3.5], [0.0, FOCAL, CY], [0.0, 0.0, 1.0]])
BOX_ROWS, BOX_COLS, BOX_BASE = slice(10, 27), slice(2, 6), 26  # the box spans the horizon (row 15.5)


def street(box_scale: "float | None" = 1.0) -> torch.Tensor:
    """(1,1,32,8) z-depth: ground z = f·h / (y − c_y) below the horizon (capped by the wall), the
    wall above it; with a box standing at row 26 (its depth the ground's there) times ``box_scale``."""
    rows = torch.arange(32, dtype=torch.float32)[:, None].expand(32, 8)
    ground = FOCAL * CAMERA_HEIGHT / (rows - CY)
    depth = torch.where((rows > CY) & (ground < WALL), ground, torch.full_like(ground, WALL))
    if box_scale is not None:
        depth = depth.clone()
        depth[BOX_ROWS, BOX_COLS] = box_scale * FOCAL * CAMERA_HEIGHT / (BOX_BASE - CY)
    return depth[None, None]


def test_nothing_standing_on_the_ground_floats():
    for scale in (None, 1.0):  # the empty street, and the box standing on it
        assert torch.equal(floating_mask(street(scale), K_FLOAT, 0.15), torch.ones(1, 1, 32, 8))


def test_a_box_nearer_than_the_ground_at_its_foot_floats_below_the_horizon_only():
    mask = floating_mask(street(0.6), K_FLOAT, 0.15)[0, 0]  # 1.714 m above ground at 2.609 m: log 0.42 > 0.15
    expected = torch.ones(32, 8)
    expected[16:27, BOX_COLS] = 0  # rows 16 … 26 lie below c_y = 15.5; rows 10 … 15 above it are kept
    assert torch.equal(mask, expected)


def test_the_margin_decides_how_much_nearer_counts():
    # the farthest pixel beneath the box is the ground just under its foot, row 27: 30/11.5 = 2.609 m;
    # the box at 0.85 · 30/10.5 = 2.429 m is nearer by log(2.609/2.429) = 0.072
    near = street(0.85)
    assert floating_mask(near, K_FLOAT, 0.15).min() == 1
    assert floating_mask(near, K_FLOAT, 0.05)[0, 0, 16:27, BOX_COLS].max() == 0


def test_each_image_has_its_own_horizon_row():
    depth = torch.cat([street(0.6), street(0.6)])
    K = torch.stack([K_FLOAT, K_FLOAT.clone()])
    K[1, 1, 2] = 20.5  # the second camera's horizon five rows lower
    mask = floating_mask(depth, K, 0.15)
    assert mask[0, 0, 16:27, BOX_COLS].max() == 0 and mask[1, 0, 16:21, BOX_COLS].min() == 1
    assert mask[1, 0, 21:27, BOX_COLS].max() == 0


def test_rendered_static_corridor_has_no_floating_pixels_and_the_mask_has_no_gradient():
    seq = render_sequence("corridor", 4, 64, 224, seed=3, num_moving=0)
    st = sequence_tensors(seq)
    depth = st.depth.clone().requires_grad_(True)
    mask = floating_mask(depth, st.K, 0.15)
    assert not mask.requires_grad
    assert mask.mean() > 0.9999, float(1 - mask.mean())  # at most a pixel or two of aliasing


@pytest.mark.parametrize("bad", [0, -0.1, float("inf"), float("nan"), True, "0.15"])
def test_floating_mask_rejects_bad_margins(bad):
    with pytest.raises(ValueError, match="margin: expected a finite number > 0"):
        floating_mask(street(), K_FLOAT, bad)


def test_floating_mask_checks_shapes():
    with pytest.raises(ValueError, match=r"K: expected shape \(3,3\), got \(4, 4\)"):
        floating_mask(street(), torch.eye(4), 0.15)
    with pytest.raises(ValueError, match="K: expected batch size 1"):
        floating_mask(street(), torch.eye(3).expand(2, 3, 3), 0.15)
    with pytest.raises(ValueError, match="depth"):
        floating_mask(street()[0], K_FLOAT, 0.15)


# The ground-contact term (NOT in the paper): floating pixels pulled onto the ground at their foot.
def test_ground_contact_is_zero_when_nothing_floats():
    for scale in (None, 1.0, 0.85):  # the empty street, the box standing on it, the box 7 % nearer (< the margin)
        assert float(ground_contact_loss(street(scale), K_FLOAT, 0.15)) == 0.0


def test_ground_contact_of_a_floating_box_is_its_log_gap_to_the_ground_at_its_foot():
    # the box at 0.6 · 30/10.5 = 1.714 m floats on rows 16 … 26 of its 4 columns (44 pixels); the farthest
    # pixel beneath each is the ground under its foot, row 27: 30/11.5 = 2.609 m; mean over 32·8 pixels
    depth = street(0.6).requires_grad_(True)
    gap = math.log((FOCAL * CAMERA_HEIGHT / (27 - CY)) / (0.6 * FOCAL * CAMERA_HEIGHT / (BOX_BASE - CY)))
    loss = ground_contact_loss(depth, K_FLOAT, 0.15)
    assert float(loss.detach()) == pytest.approx(44 * gap / 256, rel=1e-6)
    loss.backward()
    expected = torch.zeros(32, 8)
    expected[16:27, BOX_COLS] = -1 / (256 * 0.6 * FOCAL * CAMERA_HEIGHT / (BOX_BASE - CY))  # d(−log D)/dD / N
    assert torch.allclose(depth.grad[0, 0], expected, rtol=1e-5, atol=0)


def test_descending_ground_contact_sets_the_floating_box_back_on_the_ground():
    log_box = torch.tensor(math.log(0.6 * FOCAL * CAMERA_HEIGHT / (BOX_BASE - CY)), requires_grad=True)
    optimizer = torch.optim.SGD([log_box], lr=0.25)  # 44/256 · 0.25 = 0.043 in log depth a step
    for _ in range(30):
        depth = street(None).clone()
        depth[0, 0, BOX_ROWS, BOX_COLS] = log_box.exp()
        optimizer.zero_grad()
        ground_contact_loss(depth, K_FLOAT, 0.15).backward()
        optimizer.step()
    foot = FOCAL * CAMERA_HEIGHT / (27 - CY)  # the ground beneath the box
    assert foot * math.exp(-0.15) <= math.exp(float(log_box.detach())) <= foot  # within the margin: it no longer floats


def test_ground_contact_checks_its_arguments():
    with pytest.raises(ValueError, match="margin: expected a finite number > 0"):
        ground_contact_loss(street(0.6), K_FLOAT, 0)
    with pytest.raises(ValueError, match=r"K: expected shape \(3,3\), got \(4, 4\)"):
        ground_contact_loss(street(0.6), torch.eye(4), 0.15)
