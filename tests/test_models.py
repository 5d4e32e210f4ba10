"""models/: encoder layout and torchvision loading, DepthNet, PoseNet, counts, gradients."""
import copy

import pytest
import torch
from torch.nn import functional as F

from scdepth_mini.models import (
    DepthNet, DispDecoder, FrameBatchNorm2d, PoseNet, ResNetEncoder, count_parameters, depth_to_logit,
    disp_to_depth, frames_apart, load_torchvision_state_dict,
)

MIN_DEPTH, MAX_DEPTH = 1 / 10.01, 100.0


def torchvision_layout(block, blocks, in_channels=3):
    """Key -> shape of a torchvision ResNet state_dict, written from the architecture
    description (not from our module): stem 7×7 conv + BN, four stages of widths 64..512,
    a 1×1 conv + BN ``downsample`` on a stage's first block when stride or width change,
    and the 1000-way ``fc``."""
    shapes = {}

    def conv(key, cout, cin, k):
        shapes[f"{key}.weight"] = (cout, cin, k, k)

    def bn(key, c):
        for name in ("weight", "bias", "running_mean", "running_var"):
            shapes[f"{key}.{name}"] = (c,)
        shapes[f"{key}.num_batches_tracked"] = ()

    conv("conv1", 64, in_channels, 7)
    bn("bn1", 64)
    cin = 64
    for stage, (planes, n) in enumerate(zip((64, 128, 256, 512), blocks), start=1):
        stride = 1 if stage == 1 else 2
        for b in range(n):
            key = f"layer{stage}.{b}"
            if block == "basic":
                cout = planes
                conv(f"{key}.conv1", planes, cin, 3), bn(f"{key}.bn1", planes)
                conv(f"{key}.conv2", planes, planes, 3), bn(f"{key}.bn2", planes)
            else:  # bottleneck, expansion 4
                cout = 4 * planes
                conv(f"{key}.conv1", planes, cin, 1), bn(f"{key}.bn1", planes)
                conv(f"{key}.conv2", planes, planes, 3), bn(f"{key}.bn2", planes)
                conv(f"{key}.conv3", cout, planes, 1), bn(f"{key}.bn3", cout)
            if b == 0 and (stride != 1 or cin != cout):
                conv(f"{key}.downsample.0", cout, cin, 1), bn(f"{key}.downsample.1", cout)
            cin = cout
    shapes["fc.weight"], shapes["fc.bias"] = (1000, cin), (1000,)
    return shapes


def n_params(shapes):
    """Parameters (not BN buffers) in a layout."""
    return sum(torch.Size(s).numel() for k, s in shapes.items()
               if not k.endswith(("running_mean", "running_var", "num_batches_tracked")))


def random_state_dict(shapes, seed=1):
    g = torch.Generator().manual_seed(seed)
    return {k: torch.tensor(7) if k.endswith("num_batches_tracked") else torch.randn(s, generator=g)
            for k, s in shapes.items()}


R18 = torchvision_layout("basic", (2, 2, 2, 2))


# --- encoders -------------------------------------------------------------------------

@pytest.mark.parametrize("name, channels", [("resnet18", [64, 64, 128, 256, 512]),
                                            ("tiny", [16, 16, 32, 64, 128])])
def test_encoder_features_are_five_levels(name, channels):
    enc = ResNetEncoder(name)
    feats = enc(torch.randn(2, 3, 64, 96))
    assert enc.num_ch_enc == channels
    assert [tuple(f.shape) for f in feats] == [(2, c, 64 // 2 ** (i + 1), 96 // 2 ** (i + 1))
                                               for i, c in enumerate(channels)]


def test_resnet18_layout_and_parameter_count():
    # torchvision resnet18: 11,689,512 parameters, of which fc = 512·1000 + 1000 = 513,000
    assert n_params(R18) == 11_689_512
    enc = ResNetEncoder("resnet18")
    assert count_parameters(enc) == 11_689_512 - 513_000 == 11_176_512
    own = {k: tuple(v.shape) for k, v in enc.state_dict().items()}
    assert own == {k: s for k, s in R18.items() if not k.startswith("fc.")}


def test_resnet50_layout_count_and_depth():
    # the only resnet50 in the suite. torchvision resnet50: 25,557,032 parameters incl.
    # fc = 2048·1000 + 1000 = 2,049,000
    layout = torchvision_layout("bottleneck", (3, 4, 6, 3))
    assert n_params(layout) == 25_557_032
    torch.manual_seed(0)
    net = DepthNet("resnet50").eval()
    assert net.encoder.num_ch_enc == [64, 256, 512, 1024, 2048]
    assert count_parameters(net.encoder) == 25_557_032 - 2_049_000 == 23_508_032
    own = {k: tuple(v.shape) for k, v in net.encoder.state_dict().items()}
    assert own == {k: s for k, s in layout.items() if not k.startswith("fc.")}
    with torch.no_grad():
        depth = net(torch.randn(1, 3, 64, 64))
    assert depth.shape == (1, 1, 64, 64) and torch.isfinite(depth).all()


def test_encoder_init_is_torchvision_like():
    enc = ResNetEncoder("resnet18")
    assert torch.equal(enc.bn1.weight, torch.ones(64)) and torch.equal(enc.bn1.bias, torch.zeros(64))
    # kaiming normal, fan_out, ReLU gain: std = sqrt(2 / (cout·k·k))
    std = float(enc.layer4[1].conv2.weight.detach().std())
    assert abs(std - (2 / (512 * 9)) ** 0.5) < 0.05 * std


def test_frame_batchnorm_normalises_each_slice_as_its_own_call():
    """Under frames_apart(net, 3) a training-mode BatchNorm on a (3·B,C,H,W) stack equals three
    nn.BatchNorm2d calls on the slices, in order (outputs, running mean / var updated with the
    momentum once per slice, num_batches_tracked 3); outside the block it is one plain call."""
    torch.manual_seed(0)
    bn, ref = FrameBatchNorm2d(4), torch.nn.BatchNorm2d(4)
    x = torch.randn(6, 4, 5, 7) * torch.tensor([1.0, 3.0, 0.5, 2.0]).reshape(1, 4, 1, 1) + 1
    with frames_apart(bn, 3):
        y = bn(x)
    want = torch.cat([ref(x[k:k + 2]) for k in (0, 2, 4)])
    torch.testing.assert_close(y, want)
    for a, b in zip(bn.buffers(), ref.buffers()):
        torch.testing.assert_close(a, b)
    assert int(bn.num_batches_tracked) == 3 and bn.frames == 1
    plain = copy.deepcopy(bn)
    torch.testing.assert_close(plain(x), F.batch_norm(x, None, None, bn.weight, bn.bias, True))
    bn.eval()
    with frames_apart(bn, 3):  # eval mode: running statistics, per image already
        torch.testing.assert_close(bn(x), ref.eval()(x))


def test_frames_apart_restores_and_refuses_bad_input():
    """The encoders' BatchNorm layers are FrameBatchNorm2d (torchvision keys unchanged); the
    block resets them even when the forward raises; a batch that is not k equal slices and a
    frames value that is not an int ≥ 1 are clear errors."""
    enc = ResNetEncoder("tiny").train()
    layers = [m for m in enc.modules() if isinstance(m, torch.nn.BatchNorm2d)]
    assert layers and all(isinstance(m, FrameBatchNorm2d) for m in layers)
    with pytest.raises(ValueError, match=r"x: expected a batch of 3 equal slices \(frames_apart\), got 4 rows"):
        with frames_apart(enc, 3):
            assert all(m.frames == 3 for m in layers)
            enc(torch.randn(4, 3, 64, 64))
    assert all(m.frames == 1 for m in layers)
    for bad in (0, 1.5, True, "2"):
        with pytest.raises(ValueError, match="frames: expected an int ≥ 1, got"):
            with frames_apart(enc, bad):
                pass


# --- loading torchvision weights -------------------------------------------------------

def test_load_torchvision_state_dict_copies_values_and_ignores_fc(tmp_path):
    sd = random_state_dict(R18)
    enc = load_torchvision_state_dict(ResNetEncoder("resnet18"), sd)
    assert torch.equal(enc.layer3[1].conv2.weight, sd["layer3.1.conv2.weight"])
    assert torch.equal(enc.layer2[0].downsample[0].weight, sd["layer2.0.downsample.0.weight"])
    assert torch.equal(enc.layer2[0].downsample[1].running_var, sd["layer2.0.downsample.1.running_var"])
    assert torch.equal(enc.conv1.weight, sd["conv1.weight"])
    assert not any(k.startswith("fc.") for k in enc.state_dict())
    path = tmp_path / "resnet18.pth"
    torch.save(sd, path)
    from_path = load_torchvision_state_dict(ResNetEncoder("resnet18"), str(path))
    assert torch.equal(from_path.layer4[1].bn2.bias, sd["layer4.1.bn2.bias"])


def test_load_tolerates_absent_num_batches_tracked():
    # torchvision's older .pth files were saved before BatchNorm had this buffer
    sd = {k: v for k, v in random_state_dict(R18).items() if not k.endswith("num_batches_tracked")}
    enc = load_torchvision_state_dict(ResNetEncoder("resnet18"), sd)
    assert torch.equal(enc.layer1[0].bn1.weight, sd["layer1.0.bn1.weight"])


@pytest.mark.parametrize("edit, message", [
    (lambda sd: sd.pop("layer2.0.downsample.1.running_var"), "missing keys: layer2.0.downsample.1.running_var"),
    (lambda sd: sd.__setitem__("layer3.1.conv2.weight", torch.zeros(256, 256, 1, 1)),
     "layer3.1.conv2.weight: expected (256, 256, 3, 3), got (256, 256, 1, 1)"),
    (lambda sd: sd.__setitem__("layer5.0.conv1.weight", torch.zeros(1)), "unexpected keys: layer5.0.conv1.weight"),
])
def test_load_rejects_a_state_dict_that_does_not_fit(edit, message):
    sd = random_state_dict(R18)
    edit(sd)
    enc = ResNetEncoder("resnet18")
    before = enc.layer1[0].conv1.weight.clone()
    with pytest.raises(ValueError, match="state_dict") as err:
        load_torchvision_state_dict(enc, sd)
    assert message in str(err.value)
    assert torch.equal(enc.layer1[0].conv1.weight, before)  # nothing half-loaded


def test_six_channel_load_duplicates_and_halves_conv1():
    sd = random_state_dict(R18)
    enc = load_torchvision_state_dict(ResNetEncoder("resnet18", in_channels=6), sd)
    w = sd["conv1.weight"]
    assert torch.equal(enc.conv1.weight, torch.cat([w, w], 1) / 2)
    # so the pair (x, x) responds exactly as RGB x does with the torchvision weights
    x = torch.randn(1, 3, 32, 32)
    rgb = torch.nn.functional.conv2d(x, w, stride=2, padding=3)
    with torch.no_grad():
        pair = enc.conv1(torch.cat([x, x], 1))
    assert torch.allclose(pair, rgb, rtol=1e-5, atol=1e-4)  # |values| ~ 10, float32 sums


def test_pose_net_accepts_pretrained_weights():
    sd = random_state_dict(R18)
    net = PoseNet("resnet18", pretrained_state_dict=sd)
    assert torch.equal(net.encoder.layer3[1].conv2.weight, sd["layer3.1.conv2.weight"])


# --- DepthNet --------------------------------------------------------------------------

def test_disp_to_depth_bounds():
    depth = disp_to_depth(torch.tensor([0.0, 0.5, 1.0]))
    assert torch.allclose(depth, torch.tensor([100.0, 1 / 5.01, 1 / 10.01]))


def test_depth_net_shape_and_range():
    torch.manual_seed(0)
    depth = DepthNet("resnet18")(torch.randn(2, 3, 64, 96))
    assert depth.shape == (2, 1, 64, 96)
    assert torch.isfinite(depth).all() and depth.min() >= MIN_DEPTH and depth.max() <= MAX_DEPTH


@pytest.mark.parametrize("depth", [0.1, 0.2, 1 / 5.01, 0.55, 3.0, 99.0])
def test_depth_to_logit_inverts_disp_to_depth(depth):
    logit = depth_to_logit(depth)
    assert disp_to_depth(torch.sigmoid(torch.tensor(logit, dtype=torch.float64))).item() == pytest.approx(depth, rel=1e-9)
    if depth == 1 / 5.01:  # a sigmoid of one half
        assert logit == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("bad", [0.0999, 1 / 10.01, 0.05, 100.0, 150.0, -1.0, True, "1"])
def test_init_depth_outside_the_range_is_a_clear_error(bad):
    with pytest.raises(ValueError, match=r"init_depth: expected a number strictly between 0.0999 and 100 .*got"):
        DepthNet("tiny", init_depth=bad)


@pytest.mark.parametrize("num_scales", [1, 3])
def test_init_depth_sets_every_head_and_nothing_else(num_scales):
    """With the heads' weights zeroed, every pixel of every scale is init_depth; every other
    parameter is the one the same seed gives without init_depth (the default initialisation)."""
    torch.manual_seed(0)
    plain = DepthNet("tiny", num_scales=num_scales)
    torch.manual_seed(0)
    net = DepthNet("tiny", num_scales=num_scales, init_depth=0.55)
    heads = {f"decoder.convs.dispconv_{s}.1.bias" for s in range(num_scales)}
    a, b = plain.state_dict(), net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a if k not in heads)
    assert all(not torch.equal(a[k], b[k]) for k in heads)
    with torch.no_grad():
        for s in range(num_scales):
            net.decoder.convs[f"dispconv_{s}"][1].weight.zero_()
    out = net.eval()(torch.randn(2, 3, 64, 96))
    for d in (out if isinstance(out, list) else [out]):
        assert torch.allclose(d, torch.full_like(d, 0.55), rtol=1e-5)


@pytest.mark.parametrize("num_scales", [2, 4])
def test_depth_net_multi_scale_outputs(num_scales):
    depths = DepthNet("tiny", num_scales=num_scales)(torch.randn(2, 3, 64, 96))
    assert isinstance(depths, list) and len(depths) == num_scales
    assert [tuple(d.shape) for d in depths] == [(2, 1, 64 >> s, 96 >> s) for s in range(num_scales)]
    assert all(d.min() >= MIN_DEPTH and d.max() <= MAX_DEPTH for d in depths)


@pytest.mark.parametrize("num_scales", [1, 3])
def test_half_res_decoder_upsamples_its_half_size_disparity(num_scales):
    """half_res_decoder: the full-size depth is 1/(10·up(s1) + 0.01), where s1 is the scale-1
    head's sigmoid disparity (rebuilt here level by level) and up the ×2 bilinear upsampling;
    the scale-1 depth is 1/(10·s1 + 0.01)."""
    torch.manual_seed(0)
    net = DepthNet("tiny", num_scales=num_scales, half_res_decoder=True).eval()
    img = torch.randn(2, 3, 64, 96)
    out = net(img)
    depths = out if isinstance(out, list) else [out]
    assert [tuple(d.shape) for d in depths] == [(2, 1, 64 >> s, 96 >> s) for s in range(num_scales)]
    with torch.no_grad():
        disp1 = net.decoder(net.encoder(img))[0]  # the decoder's full-size (upsampled) disparity
        feats = net.encoder(img)
        x = feats[-1]
        for i in range(4, 0, -1):
            x = net.decoder.convs[f"upconv_{i}_0"](x)
            x = torch.cat([F.interpolate(x, scale_factor=2.0, mode="nearest"), feats[i - 1]], 1)
            x = net.decoder.convs[f"upconv_{i}_1"](x)
        s1 = torch.sigmoid(net.decoder.convs["dispconv_1"](x))  # (2,1,32,48)
    up = F.interpolate(s1, size=(64, 96), mode="bilinear", align_corners=False)
    assert torch.allclose(disp1, up, atol=1e-7)
    assert torch.allclose(depths[0], 1.0 / (10.0 * up + 0.01), rtol=1e-6)
    if num_scales > 1:
        assert torch.allclose(depths[1], 1.0 / (10.0 * s1 + 0.01), rtol=1e-6)


def test_half_res_decoder_drops_level_zero_parameters():
    """No upconv_0_* and no dispconv_0: 24·16·9+16 + 16·16·9+16 + 16·9+1 = 5,937 parameters
    fewer than the tiny decoder; with one scale the scale-1 head 24·9+1 = 217 comes in."""
    for num_scales, extra in ((3, 0), (1, 24 * 9 + 1)):
        full = count_parameters(DepthNet("tiny", num_scales=num_scales))
        half = DepthNet("tiny", num_scales=num_scales, half_res_decoder=True)
        assert count_parameters(half) == full - (24 * 16 * 9 + 16 + 16 * 16 * 9 + 16 + 16 * 9 + 1) + extra
        assert not any(k.startswith(("decoder.convs.upconv_0", "decoder.convs.dispconv_0")) for k in half.state_dict())
    net = DepthNet("tiny", num_scales=1, half_res_decoder=True, init_depth=0.55)  # the heads it has
    with torch.no_grad():
        net.decoder.convs["dispconv_1"][1].weight.zero_()
    assert torch.allclose(net.eval()(torch.randn(1, 3, 64, 96)), torch.full((1, 1, 64, 96), 0.55), rtol=1e-5)
    for bad in ("yes", 1, None):
        with pytest.raises(ValueError, match=f"half_res_decoder: expected True or False, got {bad!r}"):
            DepthNet("tiny", half_res_decoder=bad)


def test_depth_net_rejects_bad_input():
    net = DepthNet("tiny")
    with pytest.raises(ValueError, match=r"img: expected H and W divisible by 32 and at least 64, got \(1, 3, 64, 100\)"):
        net(torch.randn(1, 3, 64, 100))
    with pytest.raises(ValueError, match="img"):
        net(torch.randn(1, 1, 64, 64))
    with pytest.raises(ValueError, match="num_scales"):
        DepthNet("tiny", num_scales=5)
    with pytest.raises(ValueError, match="name"):
        DepthNet("resnet34")


def dispnet_decoder_count(enc, num_scales, dec=(16, 32, 64, 128, 256)):
    """The DispNet decoder's parameters by hand: ConvBlock 3×3 = cin·cout·9 + cout."""
    total = 0
    for i in range(4, -1, -1):
        cin0 = enc[4] if i == 4 else dec[i + 1]
        cin1 = dec[i] + (enc[i - 1] if i > 0 else 0)
        total += cin0 * dec[i] * 9 + dec[i] + cin1 * dec[i] * 9 + dec[i]
    return total + sum(dec[s] * 1 * 9 + 1 for s in range(num_scales))


def test_dispnet_decoder_parameter_count():
    r18 = [64, 64, 128, 256, 512]
    # upconv_4: 512·256·9+256, (256+256)·256·9+256; upconv_3: 256·128·9+128, (128+128)·128·9+128;
    # upconv_2: 128·64·9+64, (64+64)·64·9+64; upconv_1: 64·32·9+32, (32+64)·32·9+32;
    # upconv_0: 32·16·9+16, 16·16·9+16; heads 16·9+1, 32·9+1, 64·9+1, 128·9+1
    assert dispnet_decoder_count(r18, 4) == 3_152_724
    assert count_parameters(DispDecoder(r18, num_scales=4)) == 3_152_724
    net = DepthNet("resnet18")  # SC-Depth's single-scale model: only the full-size head
    assert count_parameters(net.decoder) == dispnet_decoder_count(r18, 1) == 3_150_705
    assert count_parameters(net) == 11_176_512 + 3_150_705
    tiny = DepthNet("tiny", num_scales=4)  # the tiny model's decoder is narrower: 16, 24, 32, 64, 128
    assert count_parameters(tiny.decoder) == dispnet_decoder_count([16, 16, 32, 64, 128], 4, (16, 24, 32, 64, 128))


# --- PoseNet ---------------------------------------------------------------------------

def test_pose_net_parameter_count():
    net = PoseNet("resnet18")
    # 6-channel conv1 adds 64·3·7·7 = 9,408 to the RGB encoder
    assert count_parameters(net.encoder) == 11_176_512 + 64 * 3 * 7 * 7 == 11_185_920
    decoder = 512 * 256 + 256 + 2 * (256 * 256 * 9 + 256) + 256 * 6 + 6
    assert count_parameters(net.decoder) == decoder == 1_313_030
    assert count_parameters(net) == 11_185_920 + 1_313_030
    tiny = PoseNet("tiny")
    assert count_parameters(tiny.decoder) == 128 * 64 + 64 + 2 * (64 * 64 * 9 + 64) + 64 * 6 + 6


@pytest.mark.parametrize("encoder", ["resnet18", "tiny"])
def test_pose_net_output_is_small_at_init(encoder):
    torch.manual_seed(0)
    pose = PoseNet(encoder)(torch.randn(2, 3, 64, 96), torch.randn(2, 3, 64, 96))
    assert pose.shape == (2, 6) and torch.isfinite(pose).all()
    assert 0 < pose.abs().max() < 0.05  # 0.01 · (an O(0.1) conv output)


def test_pose_net_rejects_bad_input():
    net = PoseNet("tiny")
    x = torch.randn(1, 3, 64, 64)
    with pytest.raises(ValueError, match="img_src: expected the shape of img_tgt"):
        net(x, torch.randn(2, 3, 64, 64))
    with pytest.raises(ValueError, match=r"img_tgt: expected H and W divisible by 32 and at least 64, got \(1, 3, 64, 48\)"):
        net(torch.randn(1, 3, 64, 48), torch.randn(1, 3, 64, 48))
    with pytest.raises(ValueError, match="encoder"):
        PoseNet("resnet50")


# --- gradients and determinism ---------------------------------------------------------

def assert_grads_flow(net, loss, last_conv):
    loss.backward()
    for name, p in net.named_parameters():
        assert p.grad is not None, f"{name} got no gradient"
        assert torch.isfinite(p.grad).all(), f"{name} has a non-finite gradient"
    assert last_conv.weight.grad.abs().sum() > 0


def test_pose_net_gradients_flow():
    torch.manual_seed(0)
    net = PoseNet("resnet18")
    x = torch.randn(1, 3, 64, 64)  # BN still sees 2×2 values per channel at 1/32
    assert_grads_flow(net, net(x, x).abs().sum(), net.decoder.pose_2)


def test_depth_net_gradients_flow():
    torch.manual_seed(0)
    net = DepthNet("resnet18", num_scales=4)
    loss = sum(d.mean() for d in net(torch.randn(1, 3, 64, 64)))
    assert_grads_flow(net, loss, net.decoder.convs["dispconv_0"][1])


def test_same_seed_same_weights():
    def weights(make):
        torch.manual_seed(0)
        return make().state_dict()

    for make in (lambda: DepthNet("tiny", num_scales=4), lambda: PoseNet("tiny")):
        a, b = weights(make), weights(make)
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_too_small_input_is_a_clear_error():
    # 32 px gives a 1-pixel bottleneck that the decoder's reflection padding cannot pad
    with pytest.raises(ValueError, match=r"img: expected H and W divisible by 32 and at least 64, got \(1, 3, 32, 96\)"):
        DepthNet("tiny")(torch.zeros(1, 3, 32, 96))
