"""Data: synthetic scenes with ground truth, real-video loaders, snippets and tensors."""
from .folders import FrameFiles, VideoFrames, load_image_folder, load_prepared_folder, load_video
from .motion import MotionReport, check_motion, describe, frame_differences, static_spans
from .sources import TrainingData, load_frames, load_training_data, moving_runs, render_for, training_datasets
from .rectify import RotationEstimate, derotate, estimate_rotation, rectified_sources, video_rotations
from .synthetic import DEFAULT_SIZES, METRIC_DATASET, SCENES, Sequence, load_sequence, render_sequence, save_sequence
from .tensors import SequenceTensors, denormalize, images_to_tensor, normalize, sequence_tensors

__all__ = ["DEFAULT_SIZES", "METRIC_DATASET", "SCENES", "check_motion", "denormalize", "derotate",
           "describe", "estimate_rotation", "frame_differences", "FrameFiles", "images_to_tensor",
           "load_frames", "load_image_folder", "load_prepared_folder", "load_sequence", "load_training_data", "load_video",
           "MotionReport", "moving_runs", "normalize", "rectified_sources", "render_for", "render_sequence",
           "RotationEstimate", "save_sequence", "Sequence", "sequence_tensors", "SequenceTensors",
           "static_spans", "training_datasets", "TrainingData", "video_rotations", "VideoFrames"]
