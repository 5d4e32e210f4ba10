"""Data: synthetic scenes with exact ground truth (``synthetic``), tensors for the losses."""
from .synthetic import DEFAULT_SIZES, SCENES, Sequence, load_sequence, render_sequence, save_sequence
from .tensors import SequenceTensors, denormalize, images_to_tensor, normalize, sequence_tensors

__all__ = ["DEFAULT_SIZES", "SCENES", "Sequence", "SequenceTensors", "denormalize", "images_to_tensor",
           "load_sequence", "normalize", "render_sequence", "save_sequence", "sequence_tensors"]
