"""Build the installable add-on zip.

    python build_addon.py [--out DIR]        (default: dist/)

The zip is a Blender 4.2+ extension (``blender_manifest.toml`` at its top) that
also installs as a legacy add-on (``bl_info`` in ``__init__.py``). It holds the
add-on, the torch-free part of ``motion_core`` (under ``vendor/``, put on
``sys.path`` by the add-on only when no ``motion_core`` is importable) and the
shipped angle-space weights with their model cards; 3D-position models (which
the add-on cannot key), training code, torch and tests stay out.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
ADDON = ROOT / "blender_addon"
CORE = ROOT / "motion_core"
# motion_core modules the add-on never runs: training, torch models, the command lines
# (they need tqdm or torch). The batch and the demo live in motion_cli, outside the add-on.
CORE_EXCLUDED = {"train.py", "export.py", "evaluate.py", "model_card.py", "models"}


def _position_models() -> set[str]:
    """Names of the shipped 3D-position models (weights file stems)."""
    from motion_core.runtime.weights import load_weights

    return {p.stem for p in (CORE / "weights").glob("*.npz") if load_weights(p).space == "3d"}


def _files(
    folder: Path, excluded: set[str], left_out_weights: set[str] = frozenset()
) -> list[Path]:
    out = []
    for path in sorted(folder.rglob("*")):
        relative = path.relative_to(folder)
        if relative.parts[0] in excluded or "__pycache__" in relative.parts or not path.is_file():
            continue
        if path.suffix in {".py", ".toml", ".npz", ".md"} and not (
            relative.parts[0] == "weights" and path.stem in left_out_weights
        ):
            out.append(path)
    return out


def build(out_dir: Path) -> Path:
    manifest = tomllib.loads((ADDON / "blender_manifest.toml").read_text())
    out_dir.mkdir(parents=True, exist_ok=True)
    zip_path = out_dir / f"{manifest['id']}-{manifest['version']}.zip"
    with zipfile.ZipFile(zip_path, "w", zipfile.ZIP_DEFLATED) as archive:
        top = Path(manifest["id"])  # one top folder: what a legacy add-on zip needs
        for path in _files(ADDON, set()):
            archive.write(path, (top / path.relative_to(ADDON)).as_posix())
        for path in _files(CORE, CORE_EXCLUDED, _position_models()):
            archive.write(
                path, (top / "vendor" / "motion_core" / path.relative_to(CORE)).as_posix()
            )
    return zip_path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=str(ROOT / "dist"), help="output folder (default dist/)")
    args = parser.parse_args(argv)
    path = build(Path(args.out))
    print(f"{path}: {path.stat().st_size / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
