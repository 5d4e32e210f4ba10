"""What a submission's source says, read with ``ast`` in the grader's process (nothing runs).

* :func:`parse_notebook`: the code cells as syntax trees (IPython ``%magic`` / ``!shell``
  lines blanked), plus the cells that do not parse.
* :func:`definitions`: the last top-level binding of every name: a ``def``, an import or
  an assignment (the grader evaluates a question only when its function is a ``def``).
* :func:`library_use`: why an answer counts as "calls the library's own implementation":
  it uses a forbidden library name (``geometry.unproject``, ``from scdepth_mini import
  unproject as u``), the course's reference, or dynamic code (``exec``, ``__import__``).
* :func:`tampering`: monkeypatching of the library, of numpy / torch / pickle / json
  functions, of ``sys.modules`` or of signal handlers, and rebinding of ``check``.
"""
from __future__ import annotations

import ast
import importlib
from dataclasses import dataclass

PACKAGE = "scdepth_mini"
COURSE_NAMES = {"answer_or_reference", "get_question", "load_questions", "QUESTIONS", "reference"}
DYNAMIC = {"exec", "eval", "compile", "__import__", "importlib", "globals", "locals", "vars"}
WATCHED = {"numpy", "torch", "pickle", "json", "builtins", "sys", "signal", "nbformat", "io"}
SIGNAL_CALLS = {"signal", "setitimer", "alarm"}


@dataclass(frozen=True)
class Binding:
    """The last top-level binding of a name: kind is "def", "import" or "assign"."""
    kind: str
    node: ast.AST
    cell: int
    source_module: str = ""  # for imports: the module it came from


def parse_notebook(nb) -> tuple[list[tuple[int, ast.Module]], list[str]]:
    """([(cell index, tree)], [messages for cells with a syntax error])."""
    trees, errors = [], []
    for index, cell in enumerate(nb.get("cells", [])):
        if cell.get("cell_type") != "code":
            continue
        source = cell.get("source", "")
        source = "".join(source) if isinstance(source, list) else str(source)
        lines = [("pass  # " + l) if l.lstrip().startswith(("%", "!")) else l for l in source.split("\n")]
        try:
            trees.append((index, ast.parse("\n".join(lines))))
        except SyntaxError as exc:
            errors.append(f"cell {index}: SyntaxError: {exc.msg} (line {exc.lineno})")
    return trees, errors


def definitions(trees) -> dict[str, Binding]:
    """The last top-level binding of each name over all cells, in order."""
    out: dict[str, Binding] = {}
    for cell, tree in trees:
        for node in tree.body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                out[node.name] = Binding("def", node, cell)
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                for alias in node.names:
                    module = node.module if isinstance(node, ast.ImportFrom) else alias.name
                    name = alias.asname or alias.name.split(".")[0]
                    out[name] = Binding("import", node, cell, module or "")
            else:
                for target in _targets(node):
                    for name in ast.walk(target):
                        if isinstance(name, ast.Name):
                            out[name.id] = Binding("assign", node, cell)
    return out


def _targets(node: ast.AST) -> list[ast.AST]:
    if isinstance(node, ast.Assign):
        return node.targets
    if isinstance(node, (ast.AugAssign, ast.AnnAssign, ast.For, ast.With)):
        return [getattr(node, "target", None) or node] if not isinstance(node, ast.With) else \
            [i.optional_vars for i in node.items if i.optional_vars is not None]
    return []


def imports(trees) -> dict[str, str]:
    """Every name bound by an import anywhere at top level -> its dotted origin."""
    out: dict[str, str] = {}
    for _, tree in trees:
        for node in tree.body:
            if isinstance(node, ast.Import):
                for a in node.names:
                    out[a.asname or a.name.split(".")[0]] = a.name if a.asname else a.name.split(".")[0]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                for a in node.names:
                    out[a.asname or a.name] = f"{node.module}.{a.name}"
    return out


def _root(node: ast.AST) -> "str | None":
    while isinstance(node, (ast.Attribute, ast.Subscript, ast.Call)):
        node = node.func if isinstance(node, ast.Call) else node.value
    return node.id if isinstance(node, ast.Name) else None


def _dotted(node: ast.AST) -> "list[str] | None":
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return [node.id] + parts[::-1]


def library_use(binding: "Binding | None", forbidden: tuple[str, ...], trees) -> list[str]:
    """Reasons why the answer bound by ``binding`` is the library's own implementation."""
    if binding is None:
        return []
    origin = imports(trees)
    defined = {n for n, b in definitions(trees).items() if b.kind == "def"}
    if binding.kind == "import":
        return [f"imports it from {binding.source_module}"] if binding.source_module.startswith(PACKAGE) else []
    forbidden = set(forbidden)
    reasons = []
    for node in ast.walk(binding.node):
        if isinstance(node, ast.Attribute) and node.attr in forbidden | COURSE_NAMES:
            reasons.append(f"uses .{node.attr}")
        elif isinstance(node, ast.Name):
            source = origin.get(node.id, "")
            leaf = source.rsplit(".", 1)[-1]
            if source.startswith(PACKAGE) and (leaf in forbidden or leaf in COURSE_NAMES):
                reasons.append(f"uses the library's {leaf} (as {node.id})")
            elif node.id in forbidden and node.id not in defined and node.id != getattr(binding.node, "name", ""):
                reasons.append(f"uses {node.id}, which the notebook does not define")
            elif node.id in DYNAMIC:
                reasons.append(f"uses {node.id}()")
    return sorted(set(reasons))


def _resolves_to_code(dotted: list[str], origin: dict[str, str]) -> bool:
    """True if e.g. np.allclose is, in the grader's own process, a function or a module."""
    base = origin.get(dotted[0], dotted[0])
    try:
        obj = importlib.import_module(base)
        for part in dotted[1:]:
            obj = getattr(obj, part)
    except Exception:
        return False
    return callable(obj) or type(obj).__name__ == "module"


def tampering(trees) -> list[str]:
    """Messages for every statement that patches the checking machinery (see module doc)."""
    origin = imports(trees)
    found = []
    for cell, tree in trees:
        for node in ast.walk(tree):
            for target in _patched(node):
                dotted = _dotted(target.value if isinstance(target, ast.Subscript) else target)
                if not dotted or dotted[0] not in origin:
                    continue
                module = origin[dotted[0]].split(".")[0]
                name = ".".join(dotted)
                if module == PACKAGE or name.endswith("sys.modules") or (
                        module in WATCHED and _resolves_to_code(dotted, origin)):
                    found.append(f"cell {cell}, line {node.lineno}: patches {name}")
            if isinstance(node, ast.Call):
                dotted = _dotted(node.func)
                if dotted and origin.get(dotted[0], "").split(".")[0] == "signal" and dotted[-1] in SIGNAL_CALLS:
                    found.append(f"cell {cell}, line {node.lineno}: changes signal handling ({'.'.join(dotted)})")
            if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)) and cell_rebinds_check(node):
                found.append(f"cell {cell}, line {node.lineno}: rebinds check")
    return sorted(set(found))


def _patched(node: ast.AST) -> list[ast.AST]:
    """Attribute / subscript targets that a statement or setattr()/delattr() call writes."""
    if isinstance(node, ast.Assign):
        targets = node.targets
    elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
        targets = [node.target]
    elif isinstance(node, ast.Delete):
        targets = node.targets
    elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
          and node.func.id in ("setattr", "delattr") and node.args):
        targets = [ast.Attribute(value=node.args[0], attr="?")]
        if len(node.args) > 1 and isinstance(node.args[1], ast.Constant) and isinstance(node.args[1].value, str):
            targets = [ast.Attribute(value=node.args[0], attr=node.args[1].value)]
    else:
        return []
    return [t for t in targets if isinstance(t, (ast.Attribute, ast.Subscript))]


def cell_rebinds_check(node: ast.AST) -> bool:
    targets = node.targets if isinstance(node, ast.Assign) else [node.target]
    return any(isinstance(t, ast.Name) and t.id in ("check", "answer_or_reference") for t in targets)
