"""The exported weights file: one npz, read with ``allow_pickle=False``.

Entries:

* ``meta``: a 0-d unicode array holding JSON — ``format`` (the string
  ``motion-continuation-weights``), ``format_version``, ``name``, ``model``
  (``cha`` / ``dgcn``), ``config`` (the model's plain-value configuration),
  ``skeleton`` (``h36m`` / ``cmu``), ``input_frames``, ``output_frames``,
  ``checksum`` and any ``extra`` notes.
* ``stats.mean``, ``stats.std``, ``stats.used_dims``: the normalisation.
* ``param.<name>``: the tensors the runtime needs, stored float32 or, to halve a
  large model's file, float16; they are read back as float32.

``checksum`` is the SHA-256 of every stats and param entry (name, dtype, shape
and bytes, in name order), so a file whose tensors were altered is refused even
when it still unzips.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motion_core.skeleton import SKELETONS

FORMAT = "motion-continuation-weights"
FORMAT_VERSION = 1
MODEL_KINDS = ("cha", "dgcn")


class WeightsError(ValueError):
    """A weights file that cannot be used; the message names the file and the problem."""


@dataclass(frozen=True)
class Weights:
    path: Path | None
    meta: dict
    mean: np.ndarray
    std: np.ndarray
    used_dims: np.ndarray
    params: dict[str, np.ndarray]

    @property
    def name(self) -> str:
        return self.meta["name"]

    @property
    def model(self) -> str:
        return self.meta["model"]

    @property
    def config(self) -> dict:
        return self.meta["config"]

    @property
    def skeleton(self) -> str:
        return self.meta["skeleton"]

    @property
    def space(self) -> str:
        """What the model's vectors are: "pose" (CHA), "angle" or "3d" (DGCN)."""
        return self.meta["extra"].get("space", "angle")


def tensor_checksum(arrays: dict[str, np.ndarray]) -> str:
    digest = hashlib.sha256()
    for key in sorted(arrays):
        array = np.ascontiguousarray(arrays[key])
        digest.update(f"{key}|{array.dtype.str}|{array.shape}|".encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def save_weights(
    path: str | Path,
    *,
    name: str,
    model: str,
    config: dict,
    skeleton: str,
    input_frames: int,
    output_frames: int,
    mean: np.ndarray,
    std: np.ndarray,
    used_dims: np.ndarray,
    params: dict[str, np.ndarray],
    extra: dict | None = None,
    param_dtype=np.float32,
) -> Path:
    """Write a weights file; returns its path. ``param_dtype`` float16 halves the file
    (the runtime and :func:`motion_core.export.torch_model_from_weights` then both
    run the rounded values, so they still agree)."""
    if model not in MODEL_KINDS:
        raise ValueError(f"model kind must be one of {MODEL_KINDS}, not {model!r}")
    arrays = {
        "stats.mean": np.asarray(mean, dtype=np.float64),
        "stats.std": np.asarray(std, dtype=np.float64),
        "stats.used_dims": np.asarray(used_dims, dtype=np.int64),
    }
    if np.dtype(param_dtype) not in (np.float32, np.float16):
        raise ValueError(f"parameters are stored as float32 or float16, not {param_dtype}")
    arrays.update({f"param.{k}": np.asarray(v, dtype=param_dtype) for k, v in params.items()})
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "name": name,
        "model": model,
        "config": config,
        "skeleton": skeleton,
        "input_frames": int(input_frames),
        "output_frames": int(output_frames),
        "checksum": tensor_checksum(arrays),
        "extra": extra or {},
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as handle:  # an open handle keeps numpy from appending ".npz"
        np.savez_compressed(handle, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
    return path


def load_weights(path: str | Path) -> Weights:
    """Read and check a weights file. Raises :class:`WeightsError` naming the problem."""
    path = Path(path)

    def refuse(problem: str) -> WeightsError:
        return WeightsError(f"{path}: {problem}")

    if not path.is_file():
        raise refuse("no such file")
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
    except (
        zipfile.BadZipFile,
        EOFError,
        OSError,
        ValueError,
        KeyError,
        zipfile.LargeZipFile,
    ) as error:
        raise refuse(f"not a readable weights file (truncated or corrupted?): {error}") from None
    except Exception as error:  # zlib and zipfile raise several kinds on damaged data
        raise refuse(f"not a readable weights file (truncated or corrupted?): {error!r}") from None
    if "meta" not in arrays:
        raise refuse("no 'meta' entry: not a motion-continuation weights file")
    try:
        meta = json.loads(str(arrays.pop("meta")))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise refuse(f"its 'meta' entry is not valid JSON ({error})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise refuse(f"not a {FORMAT} file")
    if meta.get("format_version") != FORMAT_VERSION:
        raise refuse(
            f"format version {meta.get('format_version')!r}; this runtime reads version "
            f"{FORMAT_VERSION} (re-export it with python -m motion_core.export)"
        )
    for key in ("name", "model", "config", "skeleton", "input_frames", "output_frames", "checksum"):
        if key not in meta:
            raise refuse(f"its metadata lacks {key!r}")
    if meta["model"] not in MODEL_KINDS:
        raise refuse(f"unknown model kind {meta['model']!r} (known: {', '.join(MODEL_KINDS)})")
    if meta["skeleton"] not in SKELETONS:
        raise refuse(f"unknown skeleton {meta['skeleton']!r} (known: {', '.join(SKELETONS)})")
    for key in ("stats.mean", "stats.std", "stats.used_dims"):
        if key not in arrays:
            raise refuse(f"missing the normalisation entry {key!r}")
    if tensor_checksum(arrays) != meta["checksum"]:
        raise refuse("checksum mismatch: the tensors were altered or damaged")
    width = SKELETONS[meta["skeleton"]].frame_width
    if arrays["stats.mean"].shape != (width,) or arrays["stats.std"].shape != (width,):
        raise refuse(
            f"normalisation statistics are {arrays['stats.mean'].shape[0]} wide, the "
            f"{meta['skeleton']} skeleton needs {width}"
        )
    params = {
        k.removeprefix("param."): v.astype(np.float32)
        for k, v in arrays.items()
        if k.startswith("param.")
    }
    return Weights(
        path, meta, arrays["stats.mean"], arrays["stats.std"], arrays["stats.used_dims"], params
    )
