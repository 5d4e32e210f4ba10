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
