"""Triangle meshes: marching cubes on a TSDF grid, vertex colours, PLY files (numpy + scikit-image).

A ``Mesh`` holds vertices (V,3) float64 in WORLD metres, faces (F,3) int64 indices into the
vertices (counter-clockwise seen from the free side: normals point towards the cameras) and
colors (V,3) uint8 RGB. PLY files are binary little-endian (or ASCII) with ``float`` vertex
coordinates, so a round trip keeps the vertices to float32 precision.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from skimage import measure

PLY_TYPES = {"char": "i1", "uchar": "u1", "short": "i2", "ushort": "u2", "int": "i4", "uint": "u4",
             "float": "f4", "double": "f8", "int8": "i1", "uint8": "u1", "int16": "i2", "uint16": "u2",
             "int32": "i4", "uint32": "u4", "float32": "f4", "float64": "f8"}


@dataclass(frozen=True)
class Mesh:
    """vertices (V,3) float64 world metres; faces (F,3) int64; colors (V,3) uint8 RGB."""

    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray

    def __post_init__(self):
        for name, arr, kind in (("vertices", self.vertices, "f"), ("faces", self.faces, "i"),
                                ("colors", self.colors, "u")):
            if not isinstance(arr, np.ndarray) or arr.ndim != 2 or arr.shape[1] != 3 or arr.dtype.kind != kind:
                got = f"{arr.dtype} {arr.shape}" if isinstance(arr, np.ndarray) else type(arr).__name__
                raise ValueError(f"{name}: expected a numpy array of shape (N,3) and kind {kind!r}, got {got}")
        if len(self.colors) != len(self.vertices):
            raise ValueError(f"colors: expected one per vertex ({len(self.vertices)}), got {len(self.colors)}")
        if len(self.faces) and (self.faces.min() < 0 or self.faces.max() >= len(self.vertices)):
            raise ValueError(f"faces: expected indices in [0, {len(self.vertices)}), "
                             f"got [{self.faces.min()}, {self.faces.max()}]")


def empty_mesh() -> Mesh:
    return Mesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3), np.uint8))


def mesh_from_grid(tsdf: np.ndarray, weight: np.ndarray, color: "np.ndarray | None",
                   origin: np.ndarray, voxel_size: float) -> Mesh:
    """Zero level set of a TSDF grid (REFERENCE_FACTS §11).

    Args:
        tsdf, weight: (nx,ny,nz) float; weight 0 = never observed.
        color: (nx,ny,nz,3) float RGB in [0,255], or None (vertices get grey 128).
        origin: (3,) world corner of voxel (0,0,0); voxel centres are origin + (idx+0.5)·voxel.
    Returns: Mesh in world coordinates. ``marching_cubes(tsdf, 0, spacing=(voxel,)*3,
    mask=weight > 0)``; a vertex interpolated along an edge with an unobserved end is no
    surface (the unobserved value is a placeholder), so faces touching one are dropped.
    Empty (V = 0) when the observed voxels hold no zero crossing.
    """
    observed = weight > 0
    values = tsdf[observed]
    if values.size == 0 or values.min() > 0 or values.max() < 0:
        return empty_mesh()
    verts, faces, _, _ = measure.marching_cubes(tsdf, 0.0, spacing=(voxel_size,) * 3, mask=observed)
    idx = verts.astype(np.float64) / voxel_size  # (V,3) voxel-index coordinates
    limit = np.array(tsdf.shape) - 1
    lo = np.clip(np.floor(idx + 1e-4).astype(np.int64), 0, limit)
    hi = np.clip(np.ceil(idx - 1e-4).astype(np.int64), 0, limit)
    good = observed[tuple(lo.T)] & observed[tuple(hi.T)]  # both ends of the vertex's edge observed
    faces = faces[good[faces].all(axis=1)]
    used = np.unique(faces)
    remap = np.full(len(verts), -1, np.int64)
    remap[used] = np.arange(len(used))
    idx, lo, hi = idx[used], lo[used], hi[used]
    if color is None:
        rgb = np.full((len(used), 3), 128, np.uint8)
    else:  # linear along the vertex's edge (what trilinear interpolation reduces to there)
        frac = np.clip((idx - lo).sum(1, keepdims=True), 0.0, 1.0)  # (V,1): lo and hi differ on one axis
        rgb = color[tuple(lo.T)] * (1 - frac) + color[tuple(hi.T)] * frac
        rgb = np.clip(np.rint(rgb), 0, 255).astype(np.uint8)
    vertices = np.asarray(origin, np.float64) + (idx + 0.5) * voxel_size
    return Mesh(vertices, remap[faces].astype(np.int64), rgb)


def write_ply(path, mesh: Mesh, binary: bool = True) -> Path:
    """Write ``mesh`` as PLY: vertex x,y,z float + red,green,blue uchar; face uchar count + int indices.

    ``binary``: binary little-endian (default) or ASCII. Returns the path.
    """
    if not isinstance(mesh, Mesh):
        raise TypeError(f"mesh: expected a Mesh, got {type(mesh).__name__}")
    path = Path(path)
    header = ["ply", f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
              f"element vertex {len(mesh.vertices)}", "property float x", "property float y", "property float z",
              "property uchar red", "property uchar green", "property uchar blue",
              f"element face {len(mesh.faces)}", "property list uchar int vertex_indices", "end_header"]
    vdt = np.dtype([("xyz", "<f4", 3), ("rgb", "u1", 3)])
    fdt = np.dtype([("n", "u1"), ("idx", "<i4", 3)])
    v = np.empty(len(mesh.vertices), vdt)
    v["xyz"], v["rgb"] = mesh.vertices, mesh.colors
    f = np.empty(len(mesh.faces), fdt)
    f["n"], f["idx"] = 3, mesh.faces
    with open(path, "wb") as out:
        out.write(("\n".join(header) + "\n").encode("ascii"))
        if binary:
            out.write(v.tobytes())
            out.write(f.tobytes())
        else:
            for row in v:
                out.write(("%.9g %.9g %.9g %d %d %d\n" % (*row["xyz"], *row["rgb"])).encode("ascii"))
            for row in f:
                out.write(("3 %d %d %d\n" % tuple(row["idx"])).encode("ascii"))
    return path


def _parse_header(raw: bytes, path) -> tuple[str, list, int]:
    """(format, elements [(name, count, [(prop, dtype or ('list', count dtype, item dtype))])], data offset)."""
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        raise ValueError(f"path: {path} is not a PLY file (no 'ply' magic / 'end_header')")
    lines = raw[:end].decode("ascii").splitlines()[1:]
    offset = end + len(b"end_header") + (2 if raw[end + 10:end + 12] == b"\r\n" else 1)
    fmt, elements = None, []
    for line in lines:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format":
            fmt = words[1]
        elif words[0] == "element":
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and words[1] == "list":
            elements[-1][2].append((words[4], ("list", PLY_TYPES[words[2]], PLY_TYPES[words[3]])))
        elif words[0] == "property":
            elements[-1][2].append((words[2], PLY_TYPES[words[1]]))
    if fmt not in ("ascii", "binary_little_endian"):
        raise ValueError(f"path: {path}: expected format ascii or binary_little_endian, got {fmt!r}")
    return fmt, elements, offset


def _element_dtype(props, endian="<") -> np.dtype:
    """Structured dtype of one element whose lists all hold 3 items (triangles)."""
    fields = []
    for name, t in props:
        if isinstance(t, tuple):
            fields += [(name + "_n", endian + t[1]), (name, endian + t[2], 3)]
        else:
            fields.append((name, endian + t))
    return np.dtype(fields)


def _read_elements(raw: bytes, fmt: str, elements, offset: int) -> dict:
    """Element name -> structured array, read from the data after the header."""
    data, pos = {}, offset
    tokens = raw[offset:].split() if fmt == "ascii" else None
    for name, count, props in elements:
        dt = _element_dtype(props)
        if fmt == "ascii":
            widths = [int(np.prod(dt[f].shape)) for f in dt.names]  # 1 per scalar, 3 per list
            table = np.array(tokens[pos - offset:pos - offset + count * sum(widths)], np.float64)
            table = table.reshape(count, sum(widths))
            pos += count * sum(widths)
            arr, col = np.zeros(count, dt), 0
            for field, w in zip(dt.names, widths):
                arr[field] = table[:, col:col + w].reshape(arr[field].shape)
                col += w
        else:
            arr = np.frombuffer(raw, dt, count, pos)
            pos += count * dt.itemsize
        data[name] = arr
    return data


def read_ply(path) -> Mesh:
    """Read a triangle-mesh PLY (ascii or binary little-endian) with x,y,z and optional
    red,green,blue vertex properties (grey 128 when absent). Non-triangle faces are an error."""
    raw = Path(path).read_bytes()
    fmt, elements, offset = _parse_header(raw, path)
    data = _read_elements(raw, fmt, elements, offset)
    v, f = data.get("vertex"), data.get("face")
    if v is None or f is None:
        raise ValueError(f"path: {path}: expected 'vertex' and 'face' elements, got {list(data)}")
    key = next(k for k in f.dtype.names if not k.endswith("_n"))
    if len(f) and (f[key + "_n"] != 3).any():
        raise ValueError(f"path: {path}: expected triangles only (3 indices per face)")
    xyz = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)
    rgb = (np.stack([v["red"], v["green"], v["blue"]], axis=1).astype(np.uint8) if "red" in v.dtype.names
           else np.full((len(v), 3), 128, np.uint8))
    return Mesh(xyz, np.asarray(f[key], np.int64).reshape(-1, 3), rgb)
