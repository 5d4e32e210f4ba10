"""Plots, interactive views and rerun recordings for notebooks and the command line (layer 2).

Nothing below layer 3 imports ``viz``. Matplotlib figures are built with the object API
(``matplotlib.figure.Figure``), so no backend is chosen and no pyplot state is touched: a
notebook shows the returned figure inline, a script saves it with :func:`save_figure`.

Submodules imported on demand (they pull in heavier packages):
    views       the pure computations behind the widgets (warp_view, mask_view, ...)
    widgets     ipywidgets apps of the book (warp_explorer, mask_explorer, ...)
    rerun_log   rerun recordings (new_recording, log_sequence, log_training, ...)
"""
from .plots import (KINDS, ablation_bars, error_map, image_grid, save_figure, to_numpy_image,
                    tracked_keypoints, training_curves, trajectory_top_view)

__all__ = ["KINDS", "ablation_bars", "error_map", "image_grid", "save_figure", "to_numpy_image",
           "tracked_keypoints", "training_curves", "trajectory_top_view"]
