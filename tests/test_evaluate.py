"""evaluate.py: Table 5's depth consistency reacts to scale-inconsistent depth."""
import torch

from scdepth_mini.data import render_sequence, sequence_tensors
from scdepth_mini.evaluate import video_consistency
from scdepth_mini.geometry import mat_to_pose_vec


class GroundTruthPoses(torch.nn.Module):
    """Stands in for PoseNet: returns the GT T_i_j pose vectors in the order they are asked."""

    def __init__(self, poses):
        super().__init__()
        self.poses, self.calls = poses, 0
        self.anchor = torch.nn.Parameter(torch.zeros(1))  # gives the module a device

    def forward(self, img_tgt, img_src):
        self.calls += 1
        return self.poses[self.calls - 1]


def test_consistent_depth_registers_and_scaled_depth_does_not():
    st = sequence_tensors(render_sequence("room", 4, 96, 128, seed=0, num_moving=0))
    poses = [mat_to_pose_vec(st.relative_pose(src=i, tgt=i + 1).double()).float() for i in range(3)]
    good = video_consistency(st.depth, GroundTruthPoses(poses), st.img, st.K, rel_threshold=0.02)
    scaled = st.depth.clone()
    scaled[1::2] *= 1.05  # every other frame 5 % off: scale-inconsistent
    bad = video_consistency(scaled, GroundTruthPoses(poses), st.img, st.K, rel_threshold=0.02)
    assert good["fitness"] > 0.9 and good["inlier_rmse_rel"] < 0.015
    assert bad["fitness"] < 0.5 * good["fitness"]
    assert good["num_correspondences"] > bad["num_correspondences"]
    # the same poses given as matrices T_{i-1}_i (what a pose_source="gt" run is scored with)
    rel = torch.stack([torch.eye(4)] + [st.relative_pose(src=i, tgt=i + 1)[0] for i in range(3)]).double().numpy()
    given = video_consistency(st.depth, None, st.img, st.K, rel_threshold=0.02, rel=rel)
    assert abs(given["fitness"] - good["fitness"]) < 1e-3 and given["inlier_rmse_rel"] < 0.015


class ConstantDepth(torch.nn.Module):
    """Stands in for DepthNet: the same depth everywhere (an untrained or collapsed network)."""

    def __init__(self, value=3.0):
        super().__init__()
        self.value = torch.nn.Parameter(torch.tensor(value))

    def forward(self, x):
        return self.value.expand(x.shape[0], 1, *x.shape[-2:])


class ZeroPose(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.anchor = torch.nn.Parameter(torch.zeros(1))

    def forward(self, img_tgt, img_src):
        return torch.zeros(img_tgt.shape[0], 6)


def test_a_constant_depth_map_scores_exactly_the_flat_baseline():
    from types import SimpleNamespace

    from scdepth_mini.evaluate import evaluate_networks
    cfg = SimpleNamespace(height=64, width=96, num_moving=1, scene="room", rectify=None)
    ev = evaluate_networks(ConstantDepth(), ZeroPose(), cfg, frames=4, seed=1000)
    # median scaling maps any constant onto each frame's GT median: the same errors as the baseline
    assert abs(ev.errors["abs_rel"] - ev.flat_abs_rel) < 1e-6 and not ev.beats_flat
    assert 0 < ev.flat_abs_rel < 1 and ev.to_dict()["flat_abs_rel"] == ev.flat_abs_rel


class NoPose(ZeroPose):
    def forward(self, img_tgt, img_src):
        raise AssertionError("a pose_source='gt' run's PoseNet is untrained and must not be used")


def test_a_gt_pose_run_is_scored_with_the_true_poses():
    from types import SimpleNamespace

    from scdepth_mini.evaluate import evaluate_networks
    cfg = SimpleNamespace(height=64, width=96, num_moving=0, scene="room", rectify=None, pose_source="gt")
    ev = evaluate_networks(ConstantDepth(), NoPose(), cfg, frames=3, seed=1000)
    assert 0 <= ev.consistency["fitness"] <= 1
