"""data/tensors.py: image conversion, the release's normalisation, sequence tensors."""
import numpy as np
import pytest
import torch

from scdepth_mini.data import denormalize, images_to_tensor, normalize, render_sequence, sequence_tensors


def test_images_to_tensor_layout_and_range():
    imgs = np.zeros((2, 4, 5, 3), np.uint8)
    imgs[0, 1, 2] = (255, 0, 51)
    t = images_to_tensor(imgs)
    assert t.shape == (2, 3, 4, 5) and t.dtype == torch.float32
    assert t[0, :, 1, 2].tolist() == pytest.approx([1.0, 0.0, 0.2])
    assert images_to_tensor(imgs[0]).shape == (3, 4, 5)
    with pytest.raises(ValueError, match=r"images: expected uint8 \(N,H,W,3\)"):
        images_to_tensor(imgs.astype(np.float32))


def test_normalize_is_the_release_constant_and_inverts():
    x = torch.tensor([0.0, 0.45, 1.0])
    assert torch.allclose(normalize(x), torch.tensor([-2.0, 0.0, 0.55 / 0.225]))
    assert torch.allclose(denormalize(normalize(x)), x)


def test_sequence_tensors_and_relative_pose():
    seq = render_sequence("corridor", 3, 32, 96, seed=0, num_moving=0)
    st = sequence_tensors(seq)
    assert st.img.shape == (3, 3, 32, 96) and st.depth.shape == (3, 1, 32, 96)
    assert st.T_w_c.dtype == torch.float64 and st.K.shape == (3, 3)
    assert torch.equal(st.depth[:, 0], torch.from_numpy(seq.depths))
    T = st.relative_pose(src=2, tgt=1)
    expected = np.linalg.inv(seq.T_w_c[2]) @ seq.T_w_c[1]
    assert T.shape == (1, 4, 4) and np.allclose(T[0].numpy(), expected, atol=1e-6)
    # driving forward: the target camera sits behind the source, so its origin has z < 0 there
    assert T[0, 2, 3] < 0
