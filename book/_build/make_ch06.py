"""Write book/06_networks.ipynb: no outputs, nbformat 4.5, stable cell ids.

Run from anywhere: ``.venv/bin/python book/_build/make_ch06.py``. ``--check`` only compares. The
notebook is the generated artefact; edit this script, not the notebook.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402  (book/_build/nbgen.py: render() and main() shared by the chapters)

CH = nbgen.Chapter("06", "06_networks.ipynb")
md, code = CH.md, CH.code



md("""
# 06 · The depth and pose networks

So far depth and pose came from the ground truth. SC-Depth learns them with two CNNs
(paper §5.1, *Network architecture*):

* **DepthNet** — one image in, one depth map out: a U-Net whose encoder is a ResNet
  (ResNet50 for the paper's best KITTI numbers, ResNet18 for its ablations and NYU) and
  whose decoder is a DispNet-style stack of up-convolutions with skip connections. ELU
  activations inside, a sigmoid at the output, and the sigmoid $x$ becomes depth through
  $D = 1/(a x + b)$, with $a, b$ chosen so that $D \\in [0.1, 100]$.
* **PoseNet** — two images in, six numbers out: a ResNet18 whose first convolution takes
  6 channels (the two images stacked), followed by four convolutions and a spatial mean.

This chapter builds both from the library (`scdepth_mini.models`), checks their sizes
against the reference architectures, shows what the two small constants — the depth
range and PoseNet's ×0.01 — do at initialisation, and loads ImageNet-layout weights.
""")

code("""
%matplotlib inline
import os
import time

FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import display

from scdepth_mini.data import denormalize, images_to_tensor, normalize, render_sequence, sequence_tensors
from scdepth_mini.demo_model import shipped_checkpoint
from scdepth_mini.models import DepthNet, PoseNet, ResNetEncoder, count_parameters, disp_to_depth
from scdepth_mini.models.depth_net import DISP_ALPHA, DISP_BETA
from scdepth_mini.models.pose_net import POSE_SCALE
from scdepth_mini.inference import predict_depths
from scdepth_mini.train import load_checkpoint
from scdepth_mini.viz import image_grid
from scdepth_mini.warp import inverse_warp
from scdepth_mini.viz.widgets import figure_app   # a figure redrawn on every slider change

torch.set_num_threads(2)
T_START = time.perf_counter()
print("fast mode:", FAST)
""")

md("""
## 1 · The encoder: five feature levels

`ResNetEncoder` is torchvision's ResNet without `avgpool`/`fc`, returning the feature after
the stem (`relu(bn1(conv1 x))`, 1/2 resolution) and after each of the four stages (1/4 …
1/32). Those five tensors are the decoder's skip connections. Since the deepest level is
1/32 of the input, height and width must be multiples of 32 (the networks say so clearly
otherwise).
""")

code("""
H, W = 128, 416                                   # the paper's small KITTI size (416 x 128)
x = torch.zeros(1, 3, H, W)
print(f"input (1,3,{H},{W})")
print(f"{'level':<7}{'resnet18':>22}{'tiny':>22}")
with torch.no_grad():
    f18, ftiny = ResNetEncoder("resnet18")(x), ResNetEncoder("tiny")(x)
for i, (a, b) in enumerate(zip(f18, ftiny)):
    print(f"{i:<7}{str(tuple(a.shape)):>22}{str(tuple(b.shape)):>22}   1/{2 ** (i + 1)}")
try:
    DepthNet("tiny")(torch.zeros(1, 3, 100, 300))
except ValueError as e:
    print("\\nwrong size ->", e)
""")

md("""
## 2 · Parameter counts

The counts below are computed from the modules; the ResNet encoders match torchvision's
models minus the classifier (resnet18: 11,689,512 − 513,000 for `fc` = 11,176,512). The
library's tests pin every one of these numbers.
""")

code("""
nets = {
    "DepthNet resnet18": DepthNet("resnet18"),
    "DepthNet resnet50": DepthNet("resnet50"),
    "DepthNet tiny": DepthNet("tiny"),
    "PoseNet resnet18": PoseNet("resnet18"),
    "PoseNet tiny": PoseNet("tiny"),
}
counts = {}
print(f"{'network':<20}{'encoder':>13}{'decoder':>13}{'total':>13}")
for name, net in nets.items():
    enc, dec = count_parameters(net.encoder), count_parameters(net.decoder)
    counts[name] = (enc, dec)
    print(f"{name:<20}{enc:>13,}{dec:>13,}{enc + dec:>13,}")

fig, ax = plt.subplots(figsize=(8, 2.8))
names = list(counts)
ax.barh(names, [c[0] / 1e6 for c in counts.values()], label="encoder")
ax.barh(names, [c[1] / 1e6 for c in counts.values()], left=[c[0] / 1e6 for c in counts.values()], label="decoder")
ax.set_xscale("log"); ax.set_xlabel("parameters (millions, log scale)"); ax.legend(); ax.invert_yaxis()
ratio = sum(counts["DepthNet resnet18"] + counts["PoseNet resnet18"]) / sum(counts["DepthNet tiny"] + counts["PoseNet tiny"])
ax.set_title(f"the tiny pair we train is {ratio:.0f}x smaller than the paper's ResNet18 pair")
plt.show()
del nets
""")

md("""
The **tiny** encoder (BasicBlocks `[1, 1, 1, 1]`, widths 16/16/32/64/128) and its matching
narrow decoder are this library's addition, not the paper's: they let a 2-core laptop train
on 64×224 images in minutes, and a trained pair ships in 2.5 MB. Everything else —
topology, skips, output activation, pose head — is the same code path as ResNet18.
""")

code("""
def forward_ms(net, *inputs, reps=1 if FAST else 5):
    \"\"\"Median wall time of one forward pass, in milliseconds.\"\"\"
    net.eval()
    times = []
    with torch.no_grad():
        net(*inputs)                                   # warm-up (first-call allocations)
        for _ in range(reps):
            t0 = time.perf_counter(); net(*inputs); times.append(1000 * (time.perf_counter() - t0))
    return float(np.median(times))


img = torch.zeros(1, 3, 64, 224)
for enc in ("tiny", "resnet18"):
    print(f"DepthNet {enc:<9} 64x224 forward: {forward_ms(DepthNet(enc), img):6.1f} ms   "
          f"PoseNet {enc}: {forward_ms(PoseNet(enc), img, img):6.1f} ms  (2 CPU threads)")
""")

md("""
## 3 · From a sigmoid to depth: $D = 1/(a x + b)$

The decoder's heads end in a sigmoid, $x \\in (0, 1)$. The release uses $a = 10$,
$b = 0.01$: $x \\to 0$ gives the far limit $1/b = 100$ and $x \\to 1$ the near limit
$1/(a+b) \\approx 0.0999$. Depth is inversely proportional to $x$, so the network's
resolution is fine near the camera and coarse far away — one reason far regions are where
monocular depth is worst. Move the sliders: $b$ alone sets the far limit, $a+b$ the near one.
""")

code("""
x_sig = torch.linspace(0.0, 1.0, 501)


def depth_range(a=DISP_ALPHA, b=DISP_BETA):
    d = disp_to_depth(x_sig, a, b)
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.semilogy(x_sig, disp_to_depth(x_sig), "k--", lw=1, label="release: a = 10, b = 0.01")
    ax.semilogy(x_sig, d, lw=2, label=f"a = {a:g}, b = {b:g}")
    ax.axhline(80, color="gray", lw=0.8); ax.text(0.72, 85, "KITTI evaluation cap 80 m", fontsize=8)
    ax.set(xlabel="sigmoid output x", ylabel="depth D (log)", ylim=(0.05, 2000),
           title=f"D in [{1 / (a + b):.4g}, {1 / b:.4g}];  x = 0.5 (an untrained net) gives D = {1 / (a / 2 + b):.3g}")
    ax.legend(fontsize=8)
    return fig


range_widget = figure_app(
    depth_range,
    a=widgets.FloatSlider(value=DISP_ALPHA, min=1.0, max=20.0, step=0.5, description="a"),
    b=widgets.FloatLogSlider(value=DISP_BETA, base=10, min=-3, max=0, step=0.1, description="b"),
)
display(range_widget)
range_widget.controls["b"].value = 0.1     # set once in code: the far limit drops to 10 m
""")

md("""
An untrained network outputs $x \\approx 0.5$ everywhere, i.e. a nearly flat depth of
about $1/(5 + 0.01) \\approx 0.2$ units. Units are arbitrary anyway — monocular training
fixes depth only up to one global scale, which evaluation removes by median scaling
(chapter 09). Here is an untrained and a trained tiny DepthNet on the same held-out frame.
""")

code("""
depth_net_trained, pose_net_trained, cfg = load_checkpoint(shipped_checkpoint("corridor", "full"))
seq = render_sequence("corridor", 4, cfg.height, cfg.width, seed=1000)
imgs = images_to_tensor(seq.images)                           # (4,3,64,224) in [0,1]
torch.manual_seed(0)
untrained = DepthNet("tiny")
d_untrained, d_trained = predict_depths(untrained, imgs[1:2]), predict_depths(depth_net_trained, imgs[1:2])
print(f"untrained depth: {float(d_untrained.min()):.3f} .. {float(d_untrained.max()):.3f}")
print(f"trained depth:   {float(d_trained.min()):.3f} .. {float(d_trained.max()):.3f}  (arbitrary units)")
print(f"GT depth:        {seq.depths[1].min():.2f} .. {seq.depths[1].max():.2f} m")
image_grid([("frame", seq.images[1], "rgb"), ("untrained DepthNet", d_untrained, "depth"),
            ("trained (shipped corridor_full)", d_trained, "depth"), ("ground truth", seq.depths[1], "depth")],
           ncols=4, panel_size=(3.6, 1.4))
""")

md("""
## 4 · PoseNet and its ×0.01

PoseNet concatenates target and source into 6 channels, encodes them, squeezes the last
feature to 256 channels (64 for tiny), applies two 3×3 convolutions and a 1×1 to 6
channels, averages over space and multiplies by **0.01**: `[tx, ty, tz, rx, ry, rz]` of
$T_{src,tgt}$ (metres in the network's own scale, Euler radians). The constant is not in
the paper. It makes a freshly initialised network predict *almost no motion*, so the first
warps are close to the identity and the photometric loss is informative from step one.
Without it, this untrained network's output (printed below, ~0.1 per component) would be a
rotation of several degrees: every pixel displaced by many pixels, before any learning.
The slider replaces 0.01 by another output scale for the same untrained network and warps
the source with the resulting pose (and GT depth).
""")

code("""
st = sequence_tensors(seq)
torch.manual_seed(0)
pose_untrained = PoseNet("tiny").eval()
with torch.no_grad():
    raw = pose_untrained(normalize(st.img[2:3]), normalize(st.img[1:2])) / POSE_SCALE   # (1,6) before x0.01
gt_pose = st.relative_pose(src=1, tgt=2)
print("untrained output before the x0.01:", np.round(raw[0].numpy(), 3))
print("ground-truth translation of this pair (m):", np.round(gt_pose[0, :3, 3].numpy(), 3))


def warp_with_scale(scale=POSE_SCALE):
    pose = raw * scale
    with torch.no_grad():
        w = inverse_warp(st.img[1:2], st.depth[2:3], pose, st.K)
    err = float(((st.img[2:3] - w.img).abs().mean(1, keepdim=True) * w.valid).sum() / w.valid.sum().clamp(min=1))
    return (image_grid([("target", st.img[2], "rgb"),
                        (f"source warped with the untrained pose x {scale:.3g}", w.img.clamp(0, 1), "rgb"),
                        (f"valid: {100 * float(w.valid.mean()):.0f}%", w.valid, "mask")],
                       ncols=3, panel_size=(3.8, 1.5),
                       title=f"|t| = {float(pose[0, :3].norm()):.3f}, |r| = {float(pose[0, 3:].norm()):.3f} rad, "
                             f"mean L1 on valid {err:.3f}"))


scale_widget = figure_app(
    warp_with_scale, scale=widgets.FloatLogSlider(value=POSE_SCALE, base=10, min=-3, max=0.5, step=0.25,
                                                  description="output scale"))
display(scale_widget)
scale_widget.controls["scale"].value = 1.0     # set once in code: without the 0.01 the first pose is degrees off
""")

md("""
## 5 · Loading ImageNet weights with torchvision's layout

The paper initialises both encoders from ImageNet. The library's encoders use torchvision's
module names (`conv1`, `bn1`, `layer3.1.conv2`, `layer2.0.downsample.0`, …), so a
torchvision `state_dict` loads with one call — nothing is ever downloaded:

```python
sd = torchvision.models.resnet18(weights="IMAGENET1K_V1").state_dict()   # on a machine that has it
depth_net = DepthNet("resnet18", pretrained_state_dict=sd)               # or a path to a saved .pth
pose_net = PoseNet("resnet18", pretrained_state_dict=sd)
```

torchvision is not installed here, so we build a `state_dict` with exactly torchvision's
keys and shapes (classifier `fc` included) from random numbers and load that. For PoseNet
the RGB `conv1` (64,3,7,7) is **duplicated along the input channels and halved**, so a
pair of identical images produces exactly the RGB response.
""")

code("""
torch.manual_seed(1)
sd = {k: torch.randn_like(v) if v.is_floating_point() else v for k, v in ResNetEncoder("resnet18").state_dict().items()}
sd["fc.weight"], sd["fc.bias"] = torch.randn(1000, 512), torch.randn(1000)      # torchvision's classifier
depth18 = DepthNet("resnet18", pretrained_state_dict=sd)
pose18 = PoseNet("resnet18", pretrained_state_dict=sd)
print("DepthNet conv1 equals the given weights:", torch.equal(depth18.encoder.conv1.weight, sd["conv1.weight"]))
w6 = pose18.encoder.conv1.weight                                               # (64,6,7,7)
print("PoseNet conv1:", tuple(w6.shape), "= [w, w] / 2:",
      torch.allclose(w6, torch.cat([sd["conv1.weight"]] * 2, 1) / 2))
img = torch.randn(1, 3, 64, 64)
same = torch.allclose(pose18.encoder.conv1(torch.cat([img, img], 1)), depth18.encoder.conv1(img), rtol=1e-4, atol=1e-4)
print("identical pair through the 6-channel conv == one image through the RGB conv:", same)
try:
    DepthNet("resnet18", pretrained_state_dict=ResNetEncoder("resnet50").state_dict())
except ValueError as e:
    print("\\nresnet50 weights into a resnet18 ->", str(e)[:240], "...")
del depth18, pose18
""")

md("""
> **Paper vs released code — the networks**
>
> * **Decoder:** the paper names the DispNet decoder of SfMLearner; the IJCV release uses
>   the Monodepth2-style decoder (`num_ch_dec = 16, 32, 64, 128, 256`, reflection-padded
>   3×3 convolutions with ELU, nearest upsampling, heads at four scales), which is what the
>   library builds. SC-Depth trains on the full-resolution head only (single scale).
> * **Depth range:** the paper says $a, b$ are chosen so that $D \\in [0.1, 100]$; the code's
>   values are $a = 10$, $b = 0.01$, i.e. $D \\in [0.0999, 100]$.
> * **PoseNet:** the ×0.01 output scale and the duplicated-and-halved 6-channel `conv1`
>   initialisation are in the code only. The paper's "four convolutional layers" are the
>   squeeze 1×1, two 3×3 and the final 1×1.
> * **Inverse pose:** the training loss needs both $T_{src,tgt}$ and $T_{tgt,src}$; the
>   release runs PoseNet a second time with the images swapped instead of inverting the
>   matrix (chapter 08), so the two are not exactly inverse to each other.
> * The **tiny** encoder/decoder is this library's addition for CPU training.
""")

md("""
## Summary

* DepthNet = ResNet encoder (5 levels, 1/2 … 1/32) + up-convolution decoder with skips;
  output $D = 1/(10\\,\\sigma + 0.01) \\in [0.0999, 100]$. Input sides must be multiples of 32.
* PoseNet = 6-channel ResNet + 4 convolutions + spatial mean, ×0.01 → `pose_vec` of $T_{src,tgt}$.
* Sizes: ResNet18 DepthNet ≈ 14.3 M parameters, PoseNet ≈ 12.5 M; the tiny pair ≈ 0.86 M + 0.39 M.
* Torchvision-layout weights load with `pretrained_state_dict=`; PoseNet expands `conv1`.

**Exercises:** `exercises/ch06_networks.ipynb` (`exercises/ch06_*.ipynb`) — `disp_to_depth`, and
the parameter counts of a ResNet stage and of the decoder by hand.
Next, chapter 07 builds the data these networks are trained on.
""")

code("""
print(f"chapter run time: {time.perf_counter() - T_START:.1f} s")
""")


TARGET, render = CH.target, CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
