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
