"""Rerun recordings of scenes, training runs, SLAM runs and meshes (layer 2; rerun-sdk 0.41).

Entity tree (the world frame is the scene's, OpenCV-like with y down, logged as RDF):

    world                          ViewCoordinates RDF (static)
    world/camera                   Transform3D = T_w_c, camera-to-world        (frame)
    world/camera/image             Pinhole: K, resolution [W,H], camera_xyz RDF
    world/camera/image/rgb         Image                                        (frame)
    world/camera/image/depth_gt    DepthImage, meter = 1                        (frame)
    world/camera/image/depth_pred  DepthImage, meter = 1                        (frame)
    world/camera/image/moving      SegmentationImage, 1 = moving object (GT)    (frame)
    world/points                   Points3D, depth back-projected, coloured     (frame)
    world/trajectory/<name>        LineStrips3D (static)
    world/slam/{map_points,keyframes}  Points3D (static); world/slam/camera (frame)
    world/mesh                     Mesh3D (static)
    masks/{valid,auto_mask,self_mask,photo_error}  Image of the pair (i ← i−1) (frame)
    curves/loss/<term>, curves/val/<metric>        Scalars                     (step)
    slam/{tracked,inliers,seconds} Scalars (frame); slam/log TextLog (frame)

Timelines: ``frame`` (sequence = frame index) and ``step`` (optimiser steps done, 1-based).
Every helper takes the ``rr.RecordingStream`` from :func:`new_recording` and numpy or torch
arrays. Training runs, SLAM runs and meshes come in as arrays and dicts (what train, slam
and fusion produce); this module imports none of them.
"""
from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from scdepth_mini.viz.rerun_runs import (FRAME, STEP, log_mesh, log_slam, log_training, log_trajectories,
                                         rrd_summary)
from scdepth_mini.viz.views import as_depth_tensor, as_image_tensor, as_K, mask_view

CAMERA, IMAGE = "world/camera", "world/camera/image"
RGB, DEPTH_GT, DEPTH_PRED, MOVING = (f"{IMAGE}/{n}" for n in ("rgb", "depth_gt", "depth_pred", "moving"))
POINTS = "world/points"
MASK_NAMES = ("valid", "auto_mask", "self_mask", "photo_error")
MOVING_CLASSES = rr.AnnotationContext([(0, "static", (0, 0, 0, 0)), (1, "moving", (255, 40, 40, 150))])
__all__ = ["FRAME", "STEP", "default_blueprint", "new_recording", "close", "notebook_asset", "notebook_viewer", "log_camera",
           "log_frame", "log_masks", "backproject", "log_sequence", "log_training", "log_trajectories",
           "log_slam", "log_mesh", "rrd_summary"]


def default_blueprint(*, images: bool = True, pred: bool = False, masks: bool = True,
                      curves: bool = False, slam: bool = False) -> rrb.Blueprint:
    """3-D view of ``world`` (left), the image / depth / mask panels (right), time series below.

    images: the RGB (+ moving-object overlay) and GT depth panels; pred: a predicted-depth
    panel; masks: the four mask panels; curves: training loss and validation plots
    (``step``); slam: the per-frame tracking plot.
    """
    hidden = [f"- {DEPTH_GT}", f"- {DEPTH_PRED}"]  # their points would double world/points
    left = [rrb.Spatial3DView(origin="world", contents=["+ $origin/**", *hidden], name="3-D")]
    if curves:
        left += [rrb.TimeSeriesView(origin="curves/loss", name="loss terms"),
                 rrb.TimeSeriesView(origin="curves/val", name="validation")]
    if slam:
        left.append(rrb.TimeSeriesView(origin="slam", name="tracking"))
    panels = [rrb.Spatial2DView(origin=IMAGE, contents=["$origin/rgb", "$origin/moving"], name="image"),
              rrb.Spatial2DView(origin=IMAGE, contents="$origin/depth_gt", name="GT depth")] if images else []
    if pred:
        panels.append(rrb.Spatial2DView(origin=IMAGE, contents="$origin/depth_pred", name="predicted depth"))
    if masks:
        panels += [rrb.Spatial2DView(origin=f"masks/{m}", name=m) for m in MASK_NAMES]
    if not panels:
        return rrb.Blueprint(rrb.Vertical(*left), collapse_panels=True)
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(*left), rrb.Grid(*panels), column_shares=[3, 2]),
                         collapse_panels=True)


def _spawn_sink(port: int) -> "rr.GrpcSink":
    """Start a native viewer (the venv's ``rerun`` when it is not on PATH) and connect to it."""
    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    rr.spawn(port=port, connect=False, executable_path=exe)
    return rr.GrpcSink(f"rerun+http://127.0.0.1:{port}/proxy")


def new_recording(app_id: str = "scdepth_mini", path=None, spawn: bool = False, serve: bool = False,
                  blueprint: "rrb.Blueprint | None" = None, recording_id: "str | None" = None,
                  port: int = 9876, web_port: int = 9090) -> rr.RecordingStream:
    """A recording stream with ``world`` logged as RDF and the moving-object classes.

    path: write an .rrd file there (folders are created); spawn: open the native viewer;
    serve: host a gRPC server on 127.0.0.1:``port`` and a web viewer on ``web_port`` (the
    URL is printed; keep the process alive). Sinks combine. With none of them the data is
    buffered in memory until :func:`notebook_viewer` (or ``rec.save``) takes it.
    blueprint: default :func:`default_blueprint`, stored in the file / sent to the viewer.
    """
    if path is not None and Path(path).suffix != ".rrd":
        raise ValueError(f"path: expected a file name ending in .rrd, got {str(path)!r}")
    if spawn and serve:
        raise ValueError("serve: expected spawn or serve, not both (both use port "
                         f"{port}); got spawn=True and serve=True")
    rec = rr.RecordingStream(app_id, recording_id=recording_id)
    rec.set_log_time_enabled(False)  # only the frame and step timelines
    bp = blueprint if blueprint is not None else default_blueprint()
    sinks = []
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(path)))
    if spawn:
        sinks.append(_spawn_sink(port))
    if serve:
        sinks.append(rr.GrpcServerSink(bind_ip="127.0.0.1", port=port))
    if sinks:
        rec.set_sinks(*sinks, default_blueprint=bp)
    if serve:
        grpc_url = f"rerun+http://127.0.0.1:{port}/proxy"
        rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=grpc_url)
        print(f"rerun web viewer: http://127.0.0.1:{web_port}/?url={grpc_url}")
    rec.log("world", rr.ViewCoordinates.RDF, static=True)
    rec.log(MOVING, MOVING_CLASSES, static=True)
    return rec


def close(rec) -> None:
    """Flush and close the recording's sinks (an .rrd file gets its footer); later logs are
    buffered in memory again."""
    rec.flush()
    rec.disconnect()


def notebook_asset() -> str:
    """Where inline viewers load the viewer code from: ``RERUN_NOTEBOOK_ASSET``, set to
    ``serve-local`` (a local asset server, offline, nothing embedded) unless already set.
    It is read once, when ``rerun_notebook`` is first imported."""
    return os.environ.setdefault("RERUN_NOTEBOOK_ASSET", "serve-local")


def notebook_viewer(rec, width: int = 960, height: int = 540, blueprint: "rrb.Blueprint | None" = None):
    """An inline viewer (``rerun.notebook.Viewer``) that works offline.

    rec: a RecordingStream made WITHOUT a path (its buffered data, and everything logged
    later, streams to the viewer), or the path of an .rrd file (read and sent once).
    The viewer's code comes from a local asset server (``RERUN_NOTEBOOK_ASSET=serve-local``,
    set here unless the environment says otherwise), so nothing is embedded in the notebook.
    """
    notebook_asset()
    from rerun.notebook import Viewer
    if isinstance(rec, (str, Path)):
        data = Path(rec).read_bytes() if Path(rec).is_file() else None
        if data is None:
            raise ValueError(f"rec: expected a RecordingStream or an existing .rrd file, got {str(rec)!r}")
        viewer = Viewer(width=width, height=height, use_global_recording=False)
        viewer._viewer.send_rrd(data)  # the public API only streams live recordings
        return viewer
    if not isinstance(rec, rr.RecordingStream):
        raise ValueError(f"rec: expected a RecordingStream or an .rrd path, got {type(rec).__name__}")
    return Viewer(width=width, height=height, recording=rec,
                  blueprint=blueprint if blueprint is not None else default_blueprint())


def _np(x, dtype=None) -> np.ndarray:
    a = np.asarray(x.detach().cpu().numpy() if hasattr(x, "detach") else x)
    return a if dtype is None else a.astype(dtype)


def log_camera(rec, K, width: int, height: int, T_w_c=None, static: bool = False) -> None:
    """Pinhole at ``world/camera/image`` (K (3,3) pixels, OpenCV RDF axes) and, when given,
    the camera pose T_w_c (4,4) camera-to-world as the Transform3D of ``world/camera``."""
    rec.log(IMAGE, rr.Pinhole(image_from_camera=as_K(K).numpy(), resolution=[width, height],
                              camera_xyz=rr.ViewCoordinates.RDF), static=static)
    if T_w_c is not None:
        T = _np(T_w_c, np.float64)
        if T.shape not in ((4, 4), (3, 4)):
            raise ValueError(f"T_w_c: expected a (4,4) camera-to-world pose, got {T.shape}")
        rec.log(CAMERA, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]), static=static)


def backproject(depth, K, T_w_c=None, img=None, stride: int = 4):
    """Every ``stride``-th pixel's 3-D point: ``depth · K⁻¹ [u,v,1]``, then ``T_w_c`` if given.

    depth (H,W) metres > 0; K (3,3); T_w_c (4,4); img (H,W,3) uint8 or [0,1] float.
    Returns (pts (M,3) float32 in the world frame (camera frame without T_w_c),
    colours (M,3) uint8 or None), M = ceil(H/stride)·ceil(W/stride).
    """
    from scdepth_mini.geometry import unproject
    if not isinstance(stride, int) or stride < 1:
        raise ValueError(f"stride: expected an int >= 1, got {stride!r}")
    pts = unproject(as_depth_tensor("depth", depth), as_K(K)[None])[0, :, ::stride, ::stride]  # (3,h,w)
    pts = pts.reshape(3, -1).T.numpy().astype(np.float64)
    if T_w_c is not None:
        T = _np(T_w_c, np.float64)
        pts = pts @ T[:3, :3].T + T[:3, 3]
    colors = None
    if img is not None:
        rgb = as_image_tensor("img", img)[0, :, ::stride, ::stride]  # (3,h,w) in [0,1]
        colors = (rgb.reshape(3, -1).T.numpy() * 255 + 0.5).clip(0, 255).astype(np.uint8)
    return pts.astype(np.float32), colors


def log_masks(rec, masks: dict) -> None:
    """Each (H,W) map of ``masks`` as an Image at ``masks/<name>``: masks in [0,1] as uint8
    grey levels (255 = kept), ``photo_error`` as float32 (the viewer picks the range)."""
    for name, m in masks.items():
        a = _np(m, np.float32).squeeze()
        if a.ndim != 2:
            raise ValueError(f"masks[{name!r}]: expected an (H,W) map, got {a.shape}")
        if name != "photo_error":
            a = (a.clip(0, 1) * 255 + 0.5).astype(np.uint8)
        rec.log(f"masks/{name}", rr.Image(a, color_model="L"))


def log_frame(rec, frame: int, img, *, depth_gt=None, depth_pred=None, moving=None, T_w_c=None,
              K=None, masks: "dict | None" = None, points_stride: int = 4) -> None:
    """Everything of one frame on the ``frame`` timeline (the Pinhole: :func:`log_camera`).

    img (H,W,3) uint8; depth_gt / depth_pred (H,W) metres; moving (H,W) bool; T_w_c (4,4)
    camera-to-world; masks: {name: (H,W)} for :func:`log_masks`. With K (3,3) and T_w_c,
    every ``points_stride``-th pixel of depth_gt (else depth_pred) goes to ``world/points``
    in the world frame, coloured by img (points_stride=0: no points).
    """
    rec.set_time(FRAME, sequence=int(frame))
    img = _np(img)
    if T_w_c is not None:
        T = _np(T_w_c, np.float64)
        rec.log(CAMERA, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
    rec.log(RGB, rr.Image(img))
    for entity, d in ((DEPTH_GT, depth_gt), (DEPTH_PRED, depth_pred)):
        if d is not None:
            rec.log(entity, rr.DepthImage(_np(d, np.float32).squeeze(), meter=1.0))
    if moving is not None:
        rec.log(MOVING, rr.SegmentationImage(_np(moving).squeeze().astype(np.uint8)))
    if masks:
        log_masks(rec, masks)
    depth = depth_gt if depth_gt is not None else depth_pred
    if points_stride and depth is not None and K is not None and T_w_c is not None:
        pts, colors = backproject(depth, K, T_w_c, img, points_stride)
        rec.log(POINTS, rr.Points3D(pts, colors=colors, radii=rr.Radius.ui_points(2.0)))


def log_sequence(rec, seq, pred_depths=None, every: int = 1, points_stride: int = 4,
                 masks: bool = True, profile: str = "clean") -> list:
    """Log a rendered ``Sequence`` frame by frame; returns the frame indices logged.

    pred_depths: optional (N,H,W) or (N,1,H,W) predicted depth (as is: scale it first to
    compare with GT). every: log every ``every``-th frame. masks: the masks of the pair
    (i ← i−1) with GT depth and pose (``views.mask_view``), from the second frame on.
    Also logs the GT trajectory (``world/trajectory/gt``) and a static Pinhole.
    """
    if not isinstance(every, int) or every < 1:
        raise ValueError(f"every: expected an int >= 1, got {every!r}")
    n, h, w = seq.depths.shape
    pred = None if pred_depths is None else _np(pred_depths, np.float32).reshape(-1, h, w)
    if pred is not None and len(pred) != n:
        raise ValueError(f"pred_depths: expected {n} depth maps of {h}x{w} (one per frame), got {len(pred)}")
    log_camera(rec, seq.K, w, h, static=True)
    log_trajectories(rec, gt=seq.T_w_c)
    frames = list(range(0, n, every))
    for i in frames:
        m = None
        if masks and i > 0:
            v = mask_view(seq, i, i - 1, profile)
            m = {"valid": v.valid, "auto_mask": v.auto_mask, "self_mask": v.self_mask, "photo_error": v.error_map}
        log_frame(rec, i, seq.images[i], depth_gt=seq.depths[i], depth_pred=None if pred is None else pred[i],
                  moving=seq.motion_masks[i], T_w_c=seq.T_w_c[i], K=seq.K, masks=m, points_stride=points_stride)
    return frames
