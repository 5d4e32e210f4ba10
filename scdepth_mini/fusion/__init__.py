"""Dense fusion (layer 3): a TSDF volume from depth maps and poses, marching-cubes meshes, PLY files.

``tsdf.py`` holds ``TSDFVolume``, ``frustum_bounds`` and ``fuse``; ``mesh.py`` holds ``Mesh``,
the marching-cubes extraction and ``write_ply`` / ``read_ply``.
"""
from .mesh import Mesh, read_ply, write_ply
from .tsdf import DEFAULT_MAX_BYTES, TSDFVolume, frustum_bounds, fuse

__all__ = ["DEFAULT_MAX_BYTES", "Mesh", "TSDFVolume", "frustum_bounds", "fuse", "read_ply", "write_ply"]
