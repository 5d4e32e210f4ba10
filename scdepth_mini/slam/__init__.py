"""Pseudo-RGBD SLAM (SC-Depth §5): ORB-SLAM2's RGB-D tracking fed with predicted depth, and
a classic monocular baseline. Depth and pose guesses come in as arrays: nothing here runs a
network or reads a data set (the callers in ``cli`` and ``benchmarks`` do).
"""
from scdepth_mini.slam.mono_vo import MonoVO, MonoVOResult, run_mono_vo, scale_drift
from scdepth_mini.slam.system import PseudoRGBDSLAM, SlamResult, run_slam
from scdepth_mini.slam.tracking import TrackerConfig

__all__ = ["MonoVO", "MonoVOResult", "PseudoRGBDSLAM", "SlamResult", "TrackerConfig", "run_mono_vo",
           "run_slam", "scale_drift"]
