"""Write book/12_tsdf_fusion.ipynb: no outputs, nbformat 4.5, stable cell ids.

Run from anywhere: ``.venv/bin/python book/_build/make_ch12.py``. ``--check`` only compares. The
notebook is the generated artefact; edit this script, not the notebook.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import nbgen  # noqa: E402  (book/_build/nbgen.py: render() and main() shared by the chapters)

CH = nbgen.Chapter("12", "12_tsdf_fusion.ipynb")
md, code = CH.md, CH.code


md("""
# 12 · Dense reconstruction: fusing depth into a TSDF

The last stage of the paper's pipeline (§4.1–4.2, Fig. 5) hands the colour images, the
predicted depth maps and the SLAM's camera poses to InfiniTAMv3, which fuses them into a
dense voxel volume (Fig. 11, §5.4 "Dense multiple view reconstruction"). The paper calls it
a visual demonstration of consistency: fusion only works when the depth maps of different
frames agree on where the surfaces are. This chapter builds the same idea with the
library's numpy TSDF:

* the **truncated signed distance** update of Curless & Levoy (1996): one voxel, one ray;
* fuse **GT depth + GT poses** (the best case), then **learned depth + SLAM poses**, the
  SLAM trajectory and depth brought into metres by one Sim(3);
* extract a mesh with **marching cubes** and measure each vertex's distance to the scene's
  true static surfaces (`data.raycast.surface_distance` on `data.scenes.static_primitives`);
* a widget for the truncation distance and voxel size, and the mesh in rerun (`Mesh3D`).
""")

code("""
%matplotlib inline
import os
import tempfile
import time
from pathlib import Path

FAST = os.environ.get("SCDEPTH_FAST", "0") not in ("", "0")

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import torch
import torch.nn.functional as F
from IPython.display import display
from tqdm.auto import tqdm

from scdepth_mini.data import DEFAULT_SIZES, render_sequence
from scdepth_mini.data.raycast import surface_distance
from scdepth_mini.data.scenes import static_primitives
from scdepth_mini.data.tensors import images_to_tensor, normalize
from scdepth_mini.demo_model import shipped_checkpoint
from scdepth_mini.fusion import TSDFVolume, frustum_bounds, fuse, write_ply
from scdepth_mini.geometry import pose_vec_to_mat
from scdepth_mini.metrics.trajectory import umeyama_alignment
from scdepth_mini.slam import run_slam
from scdepth_mini.inference import predict_depths
from scdepth_mini.train import load_checkpoint
from scdepth_mini.viz import rerun_log
from scdepth_mini.viz.widgets import figure_app   # a figure redrawn on every slider change

torch.set_num_threads(2)
T_START = time.perf_counter()
print("fast mode:", FAST)
""")

md("""
## 1 · The TSDF update, one ray at a time

The volume is a grid of voxels in world coordinates, voxel $(i,j,k)$ centred at
$o + (\\text{idx} + 0.5)\\,v$. For each frame and each voxel centre $p$:

1. move it into the camera, $X_c = T_{cw}\\,p$; skip it if $z \\le 0$;
2. project it to the nearest pixel $(u, v)$ and read the measured depth $d(u,v)$;
3. the signed distance along the viewing direction is $\\text{sdf} = d(u,v) - z$: positive
   in front of the surface (free space), negative behind it;
4. if $\\text{sdf} > -\\tau$ (not too far behind the surface, where nothing was seen), fold
   $\\text{tsdf} = \\min(1, \\text{sdf}/\\tau)$ into a running average with weight +1:
   $F \\leftarrow (W F + \\text{tsdf})/(W + 1)$, $W \\leftarrow W + 1$.

The **truncation** $\\tau$ limits each measurement's influence to a band around the surface
(so that a wall does not overwrite the free space in front of another one); the **weights**
average noisy measurements. The surface is the zero crossing of $F$. Below: a camera at
the origin looking along $+z$ at a wall 2.02 m away, one column of voxels, from scratch and
with `TSDFVolume`.
""")

code("""
voxel, trunc, d_wall = 0.1, 0.3, 2.02
K_toy = np.array([[50.0, 0, 3.5], [0, 50.0, 3.5], [0, 0, 1]])                  # an 8x8-pixel camera
vol = TSDFVolume(origin=[-0.1, -0.1, 0.0], shape=(2, 2, 40), voxel_size=voxel, trunc=trunc, color=False)
vol.integrate(np.full((8, 8), d_wall, np.float32), None, K_toy, np.eye(4))
z = (np.arange(40) + 0.5) * voxel                                              # voxel centres along the ray
sdf = d_wall - z
mine = np.where(sdf > -trunc, np.minimum(1.0, sdf / trunc), np.nan)             # from scratch; NaN = not updated
lib = np.where(vol.weight[0, 0] > 0, vol.tsdf[0, 0], np.nan)
print(f"from scratch vs TSDFVolume: max difference {np.nanmax(np.abs(mine - lib)):.1e}, "
      f"same voxels updated: {np.array_equal(np.isnan(mine), np.isnan(lib))}")

fig, ax = plt.subplots(figsize=(8, 2.8), layout="constrained")
for tau in (0.15, 0.3, 0.6):
    s = d_wall - z
    ax.plot(z, np.where(s > -tau, np.minimum(1.0, s / tau), np.nan), "o-", ms=3, label=f"τ = {tau} m")
ax.axvline(d_wall, color="k", ls="--", lw=0.8, label="wall")
ax.axhline(0, color="gray", lw=0.5)
ax.set(xlabel="z along the ray (m)", ylabel="tsdf", title="one measurement: +1 in free space, 0 at the wall, unobserved behind −τ")
ax.legend(fontsize=8)
plt.show()
""")

md("""
## 2 · GT depth and GT poses

The held-out corridor (seed 1000) at 128×416, every 3rd frame fused, 0.2 m voxels, depth
beyond 15 m ignored (the far end of the corridor is sampled too coarsely to help). Pixels
of the moving car are set to "no measurement": a TSDF assumes a static world (the paper
masks its predicted depth with the self-discovered mask $M_s$ for the same reason; here we
use the renderer's motion masks). `fuse` sizes the volume from the frusta
(`frustum_bounds`) and refuses volumes that would not fit in memory before allocating.
""")

code("""
FRAMES, EVERY = (30, 3) if FAST else (300, 3)
VOXEL, MAX_DEPTH = 0.2, 15.0
H, W = DEFAULT_SIZES["corridor"]
seq = render_sequence("corridor", FRAMES, H, W, seed=1000, progress=not FAST)
idx = np.arange(0, FRAMES, EVERY)
prims = static_primitives(seq.scene, seq.seed)


def masked(depths):
    return np.where(seq.motion_masks, 0.0, depths).astype(np.float32)          # moving objects: no measurement


def reconstruct(depths, T_w_c, voxel=VOXEL, trunc=None, frames=idx, progress=False):
    \"\"\"Fuse frames of (N,H,W) metric depths with (N,4,4) poses in the renderer's world; mesh + distances (voxels).\"\"\"
    t0 = time.perf_counter()
    vol = fuse(masked(depths)[frames], seq.images[frames], seq.K, T_w_c[frames], voxel, trunc=trunc,
               max_depth=MAX_DEPTH, progress=progress)
    ms = 1e3 * (time.perf_counter() - t0) / len(frames)
    mesh = vol.extract_mesh()
    dist = surface_distance(prims, mesh.vertices) / voxel
    return vol, mesh, dist, ms


vol_gt, mesh_gt, dist_gt, ms_gt = reconstruct(seq.depths, seq.T_w_c, progress=not FAST)
print(f"{len(idx)} frames fused, {ms_gt:.0f} ms/frame; volume {vol_gt.shape} = {np.prod(vol_gt.shape) / 1e6:.2f} M voxels, "
      f"{vol_gt.num_observed / 1e6:.2f} M observed; mesh {len(mesh_gt.vertices)} vertices, {len(mesh_gt.faces)} faces")
print(f"distance of the vertices to the true surfaces: median {np.median(dist_gt):.2f} voxels "
      f"({100 * VOXEL * np.median(dist_gt):.1f} cm), 90th percentile {np.percentile(dist_gt, 90):.2f} voxels")
""")

md("""
## 3 · Learned depth and SLAM poses

Now the paper's setting: depth from the shipped `corridor_full` DepthNet, poses from the
Pseudo-RGBD SLAM of chapter 11 (learned depth, PoseNet prior). Both are in the network's
unit. One Umeyama Sim(3) fit of the SLAM positions to the GT positions gives a rotation,
translation and **one scale** $s$ for the whole video; the poses move by it and every depth
map is multiplied by the same $s$. If the depth is scale-consistent, that single number is
enough for the frames to agree.
""")

code("""
@torch.no_grad()
def network_outputs(depth_net, pose_net, images, net_size, batch=16):
    \"\"\"Depths (N,H,W) at the images' size and relative poses T_{i-1}_i (N,4,4) (PoseNet batched).\"\"\"
    x = images_to_tensor(images)
    small = F.interpolate(x, size=net_size, mode="bilinear", align_corners=False)
    depth = F.interpolate(predict_depths(depth_net, small), size=x.shape[-2:], mode="bilinear",
                          align_corners=False)[:, 0].double().numpy()
    norm = normalize(small)
    rel = np.tile(np.eye(4), (len(images), 1, 1))
    for a in range(1, len(images), batch):
        b = min(a + batch, len(images))
        rel[a:b] = pose_vec_to_mat(pose_net(norm[a:b], norm[a - 1:b - 1]).double()).numpy()
    return depth, rel


depth_net, pose_net, cfg = load_checkpoint(shipped_checkpoint("corridor", "full"))
pred, rel = network_outputs(depth_net, pose_net, seq.images, (cfg.height, cfg.width))
slam = run_slam(seq.images, pred, seq.K, rel)
gt = np.linalg.inv(seq.T_w_c[0]) @ seq.T_w_c                                   # the SLAM's world: frame 0
ok = np.isfinite(slam.T_w_c).all(axis=(1, 2))
R, t, s = umeyama_alignment(slam.T_w_c[ok, :3, 3], gt[ok, :3, 3], with_scale=True)
T_slam = slam.T_w_c.copy()
T_slam[:, :3, :3] = R @ T_slam[:, :3, :3]
T_slam[:, :3, 3] = s * T_slam[:, :3, 3] @ R.T + t
T_slam = seq.T_w_c[0] @ T_slam                                                  # back into the renderer's world
print(f"SLAM: {ok.sum()}/{FRAMES} frames tracked; Sim(3) scale s = {s:.2f} m per network unit")
fuse_idx = idx[ok[idx]]
vol_l, mesh_l, dist_l, ms_l = reconstruct(s * pred, T_slam, frames=fuse_idx)
ratios = np.array([np.median(g[m] / p[m]) for g, p, m in zip(seq.depths, pred, ~seq.motion_masks)])
print(f"per-frame median GT/pred ratios: {ratios.min():.2f} .. {ratios.max():.2f} (std/median {ratios.std() / np.median(ratios):.3f}), "
      f"median {np.median(ratios):.2f}")
# the same SLAM poses with the depth scaled by the GT's median ratio instead of the trajectory's s:
# separates "the depth's unit disagrees with the trajectory's" from "the depth itself is wrong"
vol_m, mesh_m, dist_m, _ = reconstruct(np.median(ratios) * pred, T_slam, frames=fuse_idx)
""")

code("""
table = {"GT depth + GT poses": dist_gt, "learned depth + SLAM poses (one Sim(3))": dist_l,
         "same poses, depth × GT median ratio": dist_m}
print(f"Sim(3) scale of the trajectory {s:.2f} vs median GT/pred depth ratio {np.median(ratios):.2f}")
print(f"{'':<42}{'median (vox)':>13}{'median (cm)':>13}{'p90 (vox)':>11}{'vertices':>10}")
for name, d in table.items():
    print(f"{name:<42}{np.median(d):>13.2f}{100 * VOXEL * np.median(d):>13.1f}{np.percentile(d, 90):>11.2f}{len(d):>10}")

fig, axes = plt.subplots(1, 3, figsize=(14, 3.8), layout="constrained")
bins = np.linspace(0, 6, 61)
for name, d in table.items():
    axes[0].hist(np.clip(d, 0, 6), bins=bins, histtype="step", lw=1.5, density=True, label=name)
axes[0].set(xlabel="vertex distance to the true surface (voxels)", ylabel="density")
axes[0].legend(fontsize=7)
for ax, (name, mesh, d) in zip(axes[1:], [("GT depth + GT poses", mesh_gt, dist_gt),
                                          ("learned depth + SLAM poses", mesh_l, dist_l)]):
    sc = ax.scatter(mesh.vertices[:, 0], mesh.vertices[:, 2], c=np.clip(d, 0, 4), s=0.2, cmap="viridis")
    ax.set(xlabel="x (m)", ylabel="z (m)", title=f"mesh vertices, top view: {name}", aspect="equal")
    ax.title.set_fontsize(9)
fig.colorbar(sc, ax=axes[2], label="distance (voxels, clipped at 4)")
plt.show()
""")

md("""
## 4 · Truncation and voxel size

**Explore:** re-fuse a few frames of GT depth with another voxel size and truncation (in
voxels). A truncation of about one voxel leaves the zero crossing badly sampled and holes
where neighbouring rays miss a voxel; a very wide one blurs thin structures and corners,
because measurements of one surface spill over onto the next. Small voxels sharpen the
mesh and cost memory and time with the cube of the resolution. The slice shows the fused
TSDF at the camera's height (white: never observed).
""")

code("""
few = idx[: 4 if FAST else 10]
y_cam = float(seq.T_w_c[0, 1, 3])


def explore(voxel=0.2, trunc_voxels=4.0):
    vol, mesh, d, ms = reconstruct(seq.depths, seq.T_w_c, voxel=voxel, trunc=trunc_voxels * voxel, frames=few)
    j = int(np.clip((y_cam - vol.origin[1]) / voxel - 0.5, 0, vol.shape[1] - 1))
    tsdf = np.where(vol.weight[:, j, :] > 0, vol.tsdf[:, j, :], np.nan)
    fig, ax = plt.subplots(figsize=(9, 3), layout="constrained")
    ext = [vol.origin[2], vol.origin[2] + vol.shape[2] * voxel, vol.origin[0], vol.origin[0] + vol.shape[0] * voxel]
    im = ax.imshow(tsdf, origin="lower", extent=ext, cmap="RdBu", vmin=-1, vmax=1, aspect="equal")
    fig.colorbar(im, ax=ax, label="tsdf")
    ax.set(xlabel="z (m)", ylabel="x (m)")
    ax.set_title(f"voxel {voxel} m, τ = {trunc_voxels:g} voxels: {np.prod(vol.shape) / 1e6:.2f} M voxels, {ms:.0f} ms/frame, "
                 f"{len(mesh.vertices)} vertices, median distance {np.median(d):.2f} voxels ({100 * voxel * np.median(d):.1f} cm)",
                 fontsize=9)
    return fig


tsdf_widget = figure_app(explore,
                                  voxel=widgets.Dropdown(options=[0.1, 0.2, 0.4], value=0.2, description="voxel (m)"),
                                  trunc_voxels=widgets.FloatSlider(value=4.0, min=1.0, max=10.0, step=0.5, description="τ (voxels)"))
display(tsdf_widget)
tsdf_widget.controls["trunc_voxels"].value = 1.0     # set once in code: a truncation of one voxel
""")

md("""
## 5 · The mesh in 3-D (rerun) and as a PLY file

`rerun_log.log_mesh` logs a `Mesh3D` with vertex colours (the colour volume averages the
images like the TSDF) and normals; the GT camera path goes with it. `write_ply` saves the
mesh for MeshLab or Blender.
""")

code("""
tmp = Path(tempfile.mkdtemp())
rrd_path = tmp / "ch12_mesh.rrd"
rec = rerun_log.new_recording("scdepth-ch12", path=rrd_path,
                              blueprint=rerun_log.default_blueprint(images=False, masks=False))
rerun_log.log_mesh(rec, mesh_l.vertices, mesh_l.faces, mesh_l.colors)
rerun_log.log_mesh(rec, mesh_gt.vertices, mesh_gt.faces, mesh_gt.colors, entity="world/mesh_gt")
rerun_log.log_trajectories(rec, seq.T_w_c, T_slam, name="slam_sim3")
rerun_log.close(rec)
ply = write_ply(tmp / "corridor_learned.ply", mesh_l)
print(f"{rrd_path.name}: {rrd_path.stat().st_size / 1e6:.1f} MB; {ply.name}: {ply.stat().st_size / 1e6:.1f} MB")
rerun_log.notebook_viewer(rrd_path, width=960, height=540)
""")

md("""
> **Paper vs released code — dense fusion**
>
> * **InfiniTAMv3 vs a dense numpy grid.** The paper feeds InfiniTAMv3 (voxel hashing, GPU,
>   its own tracker disabled) and shows the result only qualitatively (Fig. 11); the authors
>   note they had to make the voxels coarse outdoors to fit memory. The library uses a
>   dense axis-aligned grid bounded by the frusta, visits only the voxels inside each frame's
>   frustum, and refuses a volume larger than a memory cap before allocating it.
> * **Update rule:** nearest-pixel depth, $\\text{sdf} = d - z$ along the optical axis (not
>   the ray length), truncation at $-\\tau$, weight +1 per observation with no cap, colour
>   averaged with the same weights. InfiniTAM caps the weight (so old measurements fade)
>   and interpolates.
> * **Masks:** the paper masks predicted depth with $M_s$ (and crops it); we remove the
>   moving car with the renderer's GT motion masks — a shortcut real data does not offer.
> * **Metric:** the paper has no number for its reconstruction; we measure vertex distances
>   to the analytic surfaces, in voxels, so the two settings can be compared.
""")

md("""
## Summary

* A TSDF stores, per voxel, a running average of the truncated signed distance to the
  nearest measured surface; marching cubes turns its zero crossing into a mesh.
* With GT depth and poses the mesh lies within about a voxel of the true surfaces; with
  learned depth and SLAM poses, aligned by **one** Sim(3) for the whole video, the table
  above says how much further — the gap is what depth error and scale inconsistency cost.
* Truncation trades holes against blurred corners; voxel size trades detail against
  memory and time.

**Exercises:** `exercises/ch12_tsdf.ipynb` (voxel centres, one TSDF update). Next,
chapter 13 trains on a video of your own.
""")

code("""
print(f"chapter run time: {time.perf_counter() - T_START:.1f} s")
""")


TARGET, render = CH.target, CH.render

if __name__ == "__main__":
    sys.exit(CH.main())
