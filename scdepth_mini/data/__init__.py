"""Data: synthetic scenes with exact ground truth (``synthetic``), more loaders alongside."""
from .synthetic import DEFAULT_SIZES, SCENES, Sequence, load_sequence, render_sequence, save_sequence

__all__ = ["DEFAULT_SIZES", "SCENES", "Sequence", "load_sequence", "render_sequence", "save_sequence"]
