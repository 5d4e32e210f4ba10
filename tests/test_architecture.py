"""Enforce the library's import rules (docs/ARCHITECTURE.md): imports point down only.

Every module under scdepth_mini/ is parsed with `ast` (nothing is imported), its
intra-package imports are resolved to modules, and each is checked against the layer table
below. Adding a module means adding one line to LAYERS (and to ALLOWED when its rule is
narrower than "anything on a lower layer").
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = "scdepth_mini"
PACKAGE_DIR = Path(__file__).resolve().parents[1] / PACKAGE

# unit -> layer. A unit is a module ("warp"), a subpackage ("data") or a module inside a
# subpackage when that subpackage spans layers ("slam.frame"). The longest match wins.
LAYERS = {
    "validate": 0,  # argument checks shared by every layer (a leaf: torch only)
    "geometry": 0,
    "warp": 1,
    "masks": 1,
    "data": 1,
    "slam.frame": 1,
    "losses": 2,
    "loss_config": 2,  # LossConfig and the Table 2 rows (the objective's settings)
    "objective": 2,  # the snippet objective (Eq. 1) built from losses, masks and warp
    "models": 2,
    "inference": 2,  # depth maps and a video's poses from trained networks (no training code)
    "pose_refine": 2,  # Gauss-Newton refinement of a pair's pose on the photometric residual
    "metrics": 2,
    "viz": 2,
    "slam.matching": 2,
    "slam.tracking": 2,
    "slam.optimize": 2,
    "slam.mapping": 2,
    "slam.two_view": 2,  # ratio matching, reprojection error, triangulation (the monocular baseline)
    "slam.bundle": 2,  # windowed local bundle adjustment (scipy least_squares)
    "train_config": 2,  # TrainConfig, its presets and checks (data, loss_config, models)
    "train": 3,
    "evaluate": 3,  # scdepth-mini eval: a checkpoint on a held-out sequence (uses train's loader)
    "distributed": 2,  # DDP set-up for torchrun (torch only)
    "checkpoint": 2,  # save / read / restore training state (torch only; used by train)
    "averaging": 2,  # WeightAverage: a moving average of the weights (torch only; used by train)
    "course": 3,
    "fusion": 3,
    "slam.system": 3,
    "slam.mono_vo": 3,
    "demo_model": 3,  # the model demo: a shipped or short-trained model, evaluated and drawn
    "demo": 3,  # the foundation demo: renders, runs the objective, draws with viz
    "slam": 3,  # slam/__init__.py re-exports the system
    "pseudo_rgbd": 3,  # the bridge: network depth and PoseNet poses into slam (may import train, slam)
    "cli": 4,
    "__main__": 4,  # `python -m scdepth_mini`: calls cli.main
    "__init__": 4,  # scdepth_mini/__init__.py: the notebook-facing re-exports
}

# Units whose rule is narrower (or wider) than "any unit on a lower layer".
# None = anything in the package.
# Every unit may also import the shared leaf `validate` (SHARED).
ALLOWED: dict[str, set[str] | None] = {
    "validate": set(),
    "geometry": set(),
    "warp": {"geometry"},
    "masks": {"geometry"},
    "losses": {"geometry", "warp", "masks"},
    "loss_config": {"geometry", "warp", "losses"},
    "objective": {"geometry", "warp", "masks", "losses", "loss_config"},
    "data": {"geometry"},
    "pose_refine": {"geometry", "warp"},
    "train_config": {"data", "loss_config", "models"},
    "models": set(),  # torch only
    # inference runs the networks on images: models plus layers 0-1 (data's normalisation, derotation)
    "inference": {u for u, layer in LAYERS.items() if layer <= 1} | {"models"},
    # viz draws what layers 0-2 compute; nothing in layers 0-2 imports it (allowed_targets)
    "viz": {u for u, layer in LAYERS.items() if layer <= 2 and u != "viz"},
    "course": {u for u, layer in LAYERS.items() if layer <= 3},  # the reference solutions
    # evaluate loads checkpoints with train's loader and predicts with inference's functions
    "evaluate": {u for u, layer in LAYERS.items() if layer <= 2} | {"train"},
    "demo_model": {u for u, layer in LAYERS.items() if layer <= 2} | {"train", "evaluate"},
    "pseudo_rgbd": {u for u, layer in LAYERS.items() if layer <= 2}
    | {"train", "demo_model", "slam", "slam.system", "slam.mono_vo", "fusion"},
    "cli": None,
    "__main__": {"cli"},
    "__init__": None,
}

# slam/ takes depth as an input array: it never runs the network or reads the data sets.
FORBIDDEN_PREFIX = {"slam": {"train", "models", "data"}}

# Third-party packages a unit may import (stdlib is always fine). Absent = unrestricted.
THIRD_PARTY = {"validate": {"torch"}, "geometry": {"torch"}, "models": {"torch"}}

# Leaves every other unit may import.
SHARED = {"validate"}

# Modules that are expected to exist (foundation first); the others are checked when written.
EXPECTED = ["geometry", "warp", "masks", "losses", "objective", "data.synthetic", "cli"]


def unit_of(module: str) -> str | None:
    """'scdepth_mini.slam.frame' -> 'slam.frame'; 'scdepth_mini.data.synthetic' -> 'data'."""
    parts = module.split(".")[1:]  # drop the package name
    if not parts:
        return "__init__"
    for n in range(len(parts), 0, -1):
        candidate = ".".join(parts[:n])
        if candidate in LAYERS:
            return candidate
    return None


def allowed_targets(unit: str) -> set[str] | None:
    """The units `unit` may import (None = anything)."""
    if unit in ALLOWED:
        allowed = ALLOWED[unit]
    else:
        layer, top = LAYERS[unit], unit.split(".")[0]
        # Strictly lower layers, plus siblings in the same subpackage (slam.tracking ->
        # slam.matching), but never a higher layer.
        allowed = {u for u, lv in LAYERS.items() if lv < layer or (lv == layer and u.split(".")[0] == top)}
        allowed.discard("__init__")
    if allowed is None:
        return None
    allowed = set(allowed) | {unit}  # a subpackage's modules may import each other
    if unit not in SHARED:
        allowed |= SHARED
    for prefix, banned in FORBIDDEN_PREFIX.items():
        if unit.split(".")[0] == prefix:
            allowed -= banned
    if LAYERS[unit] <= 2 and unit != "viz":
        allowed.discard("viz")  # nothing in layers 0-2 imports viz
    return allowed


def module_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def is_module(name: str, root: Path) -> bool:
    rel = Path(*name.split(".")[1:]) if "." in name else Path()
    base = root / rel
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def imports_of(source: str, module: str, is_package: bool, root: Path) -> list[tuple[int, str, str]]:
    """(line, imported module, how) for every intra-package import in `source`."""
    found = []
    package_parts = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == PACKAGE:
                    found.append((node.lineno, alias.name, f"import {alias.name}"))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package_parts[: len(package_parts) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != PACKAGE:
                continue
            how = f"from {'.' * node.level}{node.module or ''} import ..."
            for alias in node.names:
                # `from scdepth_mini import warp` imports the unit warp; `from scdepth_mini
                # import inverse_warp` imports the package root.
                sub = f"{target}.{alias.name}"
                named = unit_of(sub)
                found.append((node.lineno, sub if named not in (None, unit_of(target)) else target, how))
    return found


def third_party_of(source: str) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names.add(node.module.split(".")[0])
    return {n for n in names if n != PACKAGE and n not in sys.stdlib_module_names}


def violations(path: Path, root: Path) -> list[str]:
    """Every broken import rule in one module file, as messages for people."""
    module = module_name(path, root)
    unit = unit_of(module)
    if unit is None:
        return [f"{module}: not in the layer table; add a line to LAYERS in {Path(__file__).name}"]
    source = path.read_text(encoding="utf-8")
    allowed = allowed_targets(unit)
    problems = []
    for line, target, how in imports_of(source, module, path.name == "__init__.py", root):
        target_unit = unit_of(target)
        if target_unit == "__init__" and unit != "__init__":
            problems.append(
                f"{path.name}:{line} ({how}) imports the package root {PACKAGE}, which "
                f"re-exports every layer; import the defining module instead"
            )
        elif target_unit is None:
            problems.append(f"{path.name}:{line} ({how}) imports {target}, which is not in LAYERS")
        elif allowed is not None and target_unit not in allowed:
            problems.append(
                f"{path.name}:{line} ({how}): {unit} (layer {LAYERS[unit]}) may not import "
                f"{target_unit} (layer {LAYERS[target_unit]}); allowed: {sorted(allowed - {unit} - SHARED) or 'nothing'}"
            )
    if unit in THIRD_PARTY:
        extra = third_party_of(source) - THIRD_PARTY[unit]
        if extra:
            problems.append(f"{path.name}: {unit} may import only {sorted(THIRD_PARTY[unit])}, got {sorted(extra)}")
    return [f"{module}: {p}" for p in problems]


def module_files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)


# --- the checks on the real package ----------------------------------------------------

@pytest.mark.parametrize("unit", sorted(u for u in LAYERS if u != "__init__"))
def test_unit_imports_point_down(unit):
    files = [p for p in module_files(PACKAGE_DIR) if unit_of(module_name(p, PACKAGE_DIR)) == unit]
    if not files:
        pytest.skip(f"{PACKAGE}.{unit} does not exist yet")
    problems = [msg for p in files for msg in violations(p, PACKAGE_DIR)]
    assert not problems, "\n".join(problems)


def test_every_module_is_in_the_layer_table():
    if not PACKAGE_DIR.is_dir():
        pytest.skip(f"{PACKAGE}/ does not exist yet")
    unknown = [module_name(p, PACKAGE_DIR) for p in module_files(PACKAGE_DIR)
               if unit_of(module_name(p, PACKAGE_DIR)) is None]
    assert not unknown, f"add these to LAYERS in {Path(__file__).name}: {unknown}"


def test_package_root_may_import_anything():
    init = PACKAGE_DIR / "__init__.py"
    if not init.is_file():
        pytest.skip(f"{PACKAGE}/__init__.py does not exist yet")
    assert not violations(init, PACKAGE_DIR)


@pytest.mark.parametrize("name", EXPECTED)
def test_foundation_module_exists(name):
    if not is_module(f"{PACKAGE}.{name}", PACKAGE_DIR):
        pytest.skip(f"{PACKAGE}.{name} is not written yet")


# --- the checker itself, on a throw-away package -----------------------------------------

def _fake_package(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / PACKAGE
    for rel, text in {"__init__.py": "", **files}.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    for sub in {Path(rel).parent for rel in files} - {Path(".")}:
        (root / sub / "__init__.py").touch()
    return root


def test_checker_accepts_downward_imports(tmp_path):
    root = _fake_package(tmp_path, {
        "validate.py": "import torch\n",
        "geometry.py": "import math\nimport torch\nfrom . import validate\n",
        "warp.py": "from .geometry import project\nfrom .validate import tensor\n",
        "masks.py": "from scdepth_mini import geometry\n",
        "losses.py": "from . import masks, warp\nfrom .geometry import unproject\n",
        "data/synthetic.py": "from ..geometry import project\nimport numpy\n",
        "data/snippets.py": "from .synthetic import render_sequence\n",
        "slam/tracking.py": "from .frame import Frame\nfrom ..geometry import project\n",
        "slam/frame.py": "import numpy\n",
        "metrics/trajectory.py": "import numpy\n",
        "cli.py": "from .viz import plots\nfrom .train import train\n",
        "demo.py": "from .viz import image_grid\nfrom .objective import snippet_loss\n",
        "viz/plots.py": "from ..objective import LossTerms\nfrom ..warp import inverse_warp\nimport numpy\n",
    })
    problems = [m for p in module_files(root) for m in violations(p, root)]
    assert problems == []


@pytest.mark.parametrize("rel, text, expect", [
    ("geometry.py", "from .warp import inverse_warp\n", "geometry (layer 0) may not import warp"),
    ("geometry.py", "import numpy\n", "may import only ['torch']"),
    ("warp.py", "from .losses import ssim_loss_map\n", "warp (layer 1) may not import losses"),
    ("warp.py", "from . import masks\n", "warp (layer 1) may not import masks"),
    ("validate.py", "from .geometry import project\n", "validate (layer 0) may not import geometry"),
    ("losses.py", "import scdepth_mini.viz.plots\n", "may not import viz"),
    ("masks.py", "from scdepth_mini import inverse_warp\n", "package root"),
    ("slam/system.py", "from ..models import DepthNet\n", "slam.system (layer 3) may not import models"),
    ("viz/grids.py", "from ..train import train\n", "viz (layer 2) may not import train"),
    ("viz/grids.py", "from ..demo import run_foundation_demo\n", "viz (layer 2) may not import demo"),
    ("objective.py", "from .viz import image_grid\n", "objective (layer 2) may not import viz"),
    ("metrics/depth.py", "from ..viz.plots import image_grid\n", "may not import viz"),
    ("gadgets.py", "", "not in the layer table"),
])
def test_checker_rejects_upward_imports(tmp_path, rel, text, expect):
    root = _fake_package(tmp_path, {rel: text, "viz/plots.py": "", "models/__init__.py": ""})
    problems = violations(root / rel, root)
    assert any(expect in p for p in problems), problems
