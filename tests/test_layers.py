"""The import graph holds the layering: arrows only run down, no package imports a
package above it (not even lazily, inside a function), and motion_core never imports bpy."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# Bottom to top. Tests and benchmarks sit above all of them.
LAYERS = ("motion_core", "blender_addon", "sample_rigs", "motion_cli")


def imports_of(path: Path, package: str) -> set[str]:
    """Top-level names of every module ``path`` imports, wherever the import sits;
    relative imports count as the file's own package."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            names.add(package if node.level else node.module.split(".")[0])
    return names


def package_imports() -> dict[str, dict[str, set[str]]]:
    """package -> {file: imported project packages}."""
    graph = {}
    for package in LAYERS:
        for path in sorted((ROOT / package).rglob("*.py")):
            imported = imports_of(path, package) & (set(LAYERS) | {"bpy"})
            graph.setdefault(package, {})[str(path.relative_to(ROOT))] = imported - {package}
    return graph


def test_no_package_imports_a_package_above_it():
    upward = [
        f"{file} imports {other}"
        for package, files in package_imports().items()
        for file, imported in files.items()
        for other in imported
        if other in LAYERS and LAYERS.index(other) > LAYERS.index(package)
    ]
    assert not upward, upward


def test_the_core_never_imports_blender():
    offenders = [f for f, imported in package_imports()["motion_core"].items() if "bpy" in imported]
    assert not offenders, offenders


def test_the_checker_sees_an_upward_import(tmp_path):
    fake = tmp_path / "module.py"
    fake.write_text("def f():\n    from motion_cli import batch\n    from . import sibling\n")
    assert imports_of(fake, "blender_addon") == {"motion_cli", "blender_addon"}


@pytest.mark.parametrize("package", LAYERS)
def test_every_layer_has_modules(package):
    assert package_imports()[package], f"{package} has no Python files: is LAYERS stale?"


# ---- the core call's own rules -------------------------------------------------------
PREDICTOR_TRAITS = ("trained",)
# The decision reads the traits and the runtime defines them; nothing else branches on them.
TRAIT_READERS = ("motion_core/recipe.py", "motion_core/runtime/")


def trait_reads(path: Path) -> list[str]:
    """``name:line .trait`` for every attribute read of a predictor trait in ``path``."""
    tree = ast.parse(path.read_text(), str(path))
    return [f"{path.name}:{node.lineno} .{node.attr}" for node in ast.walk(tree)
            if isinstance(node, ast.Attribute) and node.attr in PREDICTOR_TRAITS]


def test_nothing_but_the_decision_reads_the_predictors_traits():
    reads = [
        read
        for package in LAYERS
        for path in sorted((ROOT / package).rglob("*.py"))
        if not str(path.relative_to(ROOT)).startswith(TRAIT_READERS)
        for read in trait_reads(path)
    ]
    assert not reads, reads


def test_the_trait_checker_sees_a_read(tmp_path):
    fake = tmp_path / "probe.py"
    fake.write_text("def f(p, q):\n    return p.trained or q.trained\n")
    assert [r.split()[-1] for r in trait_reads(fake)] == [".trained", ".trained"]


def module_path(name: str) -> Path | None:
    """The file of a dotted project module name, or None where it names no module."""
    stem = ROOT / name.replace(".", "/")
    for path in (stem.with_suffix(".py"), stem / "__init__.py"):
        if path.exists():
            return path
    return None


def core_modules_imported(path: Path, seen: set[str]) -> set[str]:
    """Every ``motion_core`` module ``path`` imports, transitively (added to ``seen``)."""
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            found = module_path(name) if name.startswith("motion_core") else None
            if found is not None and name not in seen:
                seen.add(name)
                core_modules_imported(found, seen)
    return seen


def test_the_addon_path_never_imports_the_data_set_reader():
    """Rates and the row coding live with the skeletons; the file reader is for the
    command lines that read data-set files."""
    seen: set[str] = set()
    for path in sorted((ROOT / "blender_addon").rglob("*.py")):
        core_modules_imported(path, seen)
    assert "motion_core.continuation" in seen
    assert "motion_core.datasets" not in seen
