"""Layers only point down: no module of ``pipeline`` imports from a layer above its own (docs/design.md).

Every ``import`` and ``from ... import`` is read with ``ast``, those inside functions included, since a deferred
import still ties the lower layer to the higher one. Imports within one layer are allowed.

The top-level ``pipeline/__init__.py`` is the package's front door, not a layer: it gathers names from any layer
for ``import pipeline`` and registers the maze with gymnasium, so it may import from all of them. No layer may
import from it, since that reaches above every layer.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "pipeline"

# Bottom to top, the order of docs/design.md's layer table; ``reproduction`` judges the lecture's and the
# coursework's claims from what the learners and the analysis measure, so it sits above them all.
LAYERS = ("run", "envs", "modules", "losses", "tabular", "analysis", "algos", "reproduction")
RANK = {name: rank for rank, name in enumerate(LAYERS)}
FRONT_DOOR = len(LAYERS)  # ``pipeline`` itself: above every layer


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imported(tree: ast.AST, module: str, is_package: bool):
    """``(line, target, statement)`` for each module an import statement names, relative imports resolved."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name, f"import {alias.name}"
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = module.split(".")
                package = package[: len(package) - node.level + is_package]
                base = ".".join([*package, base] if base else package)
            names = ", ".join(alias.name for alias in node.names)
            statement = f"from {'.' * node.level}{node.module or ''} import {names}"
            if base == "pipeline":  # ``from pipeline import envs`` names a layer; any other name, the front door
                for alias in node.names:
                    yield node.lineno, f"pipeline.{alias.name}" if alias.name in RANK else base, statement
            else:
                yield node.lineno, base, statement
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "import_module"
            and node.args
        ):
            # importlib.import_module with a literal name, or an f-string whose literal start names the package
            arg = node.args[0]
            if isinstance(arg, ast.JoinedStr) and arg.values and isinstance(arg.values[0], ast.Constant):
                arg = arg.values[0]
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                yield node.lineno, arg.value.rstrip("."), f"import_module({ast.unparse(node.args[0])})"


def _rank(module: str) -> int | None:
    """The layer of a ``pipeline`` module; ``None`` for a module outside the package."""
    parts = module.split(".")
    if parts[0] != "pipeline":
        return None
    if len(parts) == 1:
        return FRONT_DOOR
    return RANK.get(parts[1], -1)


def _sources():
    return sorted(PACKAGE.rglob("*.py"))


def test_every_subpackage_has_a_layer():
    packages = {p.parent.name for p in PACKAGE.glob("*/__init__.py")}
    modules = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__"}
    assert not modules, f"top-level modules of pipeline/ with no layer: {sorted(modules)}; move them into a layer"
    assert packages == set(LAYERS), (
        f"pipeline's subpackages {sorted(packages)} and the layers {list(LAYERS)} differ: place each subpackage in "
        "LAYERS (and in docs/design.md's layer table)"
    )


def test_design_md_lists_the_layers_in_this_order():
    table = (ROOT / "docs" / "design.md").read_text().split("## Layers", 1)[1].split("\n## ", 1)[0]
    listed = re.findall(r"^\| `pipeline/(\w+)/` \|", table, flags=re.MULTILINE)
    assert listed == list(LAYERS), f"docs/design.md's layer table lists {listed}; the layers are {list(LAYERS)}"


def test_no_import_reaches_a_higher_layer():
    violations = []
    for path in _sources():
        module = _module_name(path)
        own = _rank(module)
        if own == FRONT_DOOR:
            continue
        assert own is not None and own >= 0, f"{path.relative_to(ROOT)} is in no layer"
        tree = ast.parse(path.read_text(), filename=str(path))
        for line, target, statement in _imported(tree, module, path.name == "__init__.py"):
            rank = _rank(target)
            if rank is not None and rank > own:
                above = "pipeline, the front door" if rank == FRONT_DOOR else LAYERS[rank]
                violations.append(f"{path.relative_to(ROOT)}:{line}: {statement}  ({LAYERS[own]} imports from {above})")
    assert not violations, "imports from a lower layer to a higher one:\n" + "\n".join(violations)
