"""Plotting helpers for notebooks and the command line (layer 2; nothing below imports it).

Matplotlib figures are built with the object API (``matplotlib.figure.Figure``), so no
backend is chosen and no pyplot state is touched: a notebook shows the returned figure
inline, a script saves it with :func:`save_figure`.
"""
from .plots import KINDS, image_grid, save_figure, to_numpy_image, training_curves

__all__ = ["KINDS", "image_grid", "save_figure", "to_numpy_image", "training_curves"]
