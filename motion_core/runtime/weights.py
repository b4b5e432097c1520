"""The exported weights file, format version 2: an uncompressed npz that numpy can read,
written by :func:`save_weights` and read back, checked, by :func:`load_weights`.

Entries, one ``.npy`` member each, in key order:

* ``meta``: a 0-d unicode array holding JSON with sorted keys — ``format`` (the string
  ``motion-continuation-weights``), ``format_version``, ``name``, ``model`` (``cha`` /
  ``dgcn``), ``config`` (the model's constructor arguments), ``skeleton`` (``h36m`` /
  ``cmu``), ``input_frames``, ``output_frames``, ``checksum`` and ``extra`` (notes;
  ``extra["space"]`` says what a DGCN's nodes are: ``angle`` or ``3d``).
* ``stats.mean``, ``stats.std`` (float64, one per row column) and ``stats.used_dims``
  (int64, the skeleton's used columns): the normalisation.
* ``param.<name>``: exactly the tensors the configuration implies, each float32 or, to
  halve a large model's file, float16; they are read back as float32.

What a file must be to load:

* Its bytes are the one layout :func:`save_weights` writes for its content: stored (not
  deflated) members, fixed dates and attributes, no extra fields, comments or gaps, and
  canonical ``.npy`` headers and JSON. A file changed anywhere, in its content or its
  structure, is refused, and nothing is ever inflated.
* ``checksum`` is the SHA-256 of the metadata (less the checksum) and of every array's
  key, dtype, shape and bytes, so altered content is refused even where it parses.
* Every configuration value has its type and range checked (the caps below), the
  parameters' names and shapes are exactly those the configuration implies, every value
  is finite, every ``std`` positive and every BatchNorm running variance non-negative.

Memory: the loader checks the file's size (at most ``MAX_FILE_BYTES``) before reading;
then, member by member, it checks the size the zip directory records against the size
the member's header (at most 4 KiB) and the configuration imply before reading the data,
and reads each once. Its peak is the arrays it returns (float32: at most twice the
stored bytes) plus the member being read: at most three times the file's size plus
4 MiB, whatever the file holds (the shipped files: 2.0 times). The caps bound what the
runtime allocates then: building a predictor, under twice its parameters' float32 bytes
(at most ``MAX_PARAMETERS`` of them); predicting, per observed window, at most about
200 MB (a CHA at every cap at once measures 182 MB; the shipped models 2 MB).

Every failure is a :class:`WeightsError` naming the file and what is wrong with it.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import struct
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from motion_core.runtime.layers import ACTIVATIONS
from motion_core.skeleton import HALVES, SKELETONS, Skeleton

FORMAT = "motion-continuation-weights"
FORMAT_VERSION = 2
MODEL_KINDS = ("cha", "dgcn")
SPACES = {"cha": ("pose",), "dgcn": ("angle", "3d")}  # the first is the default

MAX_FRAMES = 125  # any row count in a configuration: 5 s of H3.6M rows, 2.1 s of CMU's
MAX_KERNEL = 9  # CHA's temporal kernel (the thesis's is 5)
MAX_WIDTH = 1024  # any layer width (the thesis's widest is 320)
MAX_BLOCKS = 32  # DGCN blocks (the thesis's 12)
MAX_PARAMETERS = 2**26  # 256 MiB as float32; the thesis's full CHA has 19 M
MAX_META_CHARS = 2**14  # the shipped files hold about 1,000
MAX_JSON_DEPTH = 32
MAX_FILE_BYTES = 4 * MAX_PARAMETERS + 2**24  # the parameters plus room for headers and stats
_MAX_ENTRIES = 4096  # read from the zip directory before the configuration says how many
_MAX_NAME_BYTES = 256
_MAX_NPY_HEADER = 4096

# The zip layout save_weights writes (PKWARE APPNOTE 4.3): no compression, no flags, no
# extra fields, 1980-01-01 00:00 as every date, made on "Unix", mode 0644.
_LOCAL = struct.Struct("<IHHHHHIIIHH")
_CENTRAL = struct.Struct("<IHHHHHHIIIHHHHHII")
_END = struct.Struct("<IHHHHIIH")
_LOCAL_SIGNATURE, _CENTRAL_SIGNATURE, _END_SIGNATURE = 0x04034B50, 0x02014B50, 0x06054B50
_ZIP_VERSION = 20
_MADE_BY = 3 << 8 | _ZIP_VERSION
_DOS_DATE = 1 << 5 | 1
_ATTRIBUTES = 0o100644 << 16
_NPY_MAGIC = b"\x93NUMPY\x01\x00"
_NPY_HEADER = re.compile(
    r"\{'descr': '([^']*)', 'fortran_order': (True|False), 'shape': \(([0-9, ]*)\), \} *\n"
)
_RE_EXPORT = "re-export it with python -m motion_core.export"


class _Stored(NamedTuple):
    """How an entry may be stored: accepted ``.npy`` descriptors and the largest item."""

    pattern: str
    description: str
    itemsize: int


_PARAMETER = _Stored("<f[24]", "float32 or float16 ('<f4' or '<f2')", 4)
_FLOAT64 = _Stored("<f8", "float64 ('<f8')", 8)
_INT64 = _Stored("<i8", "int64 ('<i8')", 8)
_TEXT = _Stored("<U[1-9][0-9]{0,4}", "text ('<U')", 4 * MAX_META_CHARS)


class WeightsError(ValueError):
    """A weights file that cannot be used: ``str(error)`` names the file and the problem."""

    def __init__(self, path: str | Path, problem: str):
        super().__init__(f"{path}: {problem}")
        self.path = Path(path)
        self.problem = problem


class _Refused(Exception):
    """A problem found in a file's content, before the file's path is attached."""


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
        return self.meta["extra"].get("space", SPACES[self.model][0])


# ---- what a configuration implies ----


def _shown(value) -> str:
    """A value for a message, cut short (a hostile file's values can be long)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _whole(value, what: str, low: int, high: int) -> int:
    if type(value) is not int or not low <= value <= high:
        allowed = f"{low}" if low == high else f"a whole number in {low}..{high}"
        raise _Refused(f"{what} must be {allowed}, not {_shown(value)}")
    return value


def _fraction(value, what: str) -> float:
    if type(value) not in (int, float) or not 0 <= value < 1:
        raise _Refused(f"{what} must be a number in [0, 1), not {_shown(value)}")
    return value


def _exact_keys(found, expected, what: str) -> None:
    """Refuse keys missing from ``found`` or unknown to ``expected``, naming a few."""
    missing, unknown = sorted(set(expected) - set(found)), sorted(set(found) - set(expected))
    for keys, how in ((missing, "lacks"), (unknown, "has unknown")):
        if keys:
            more = f" and {len(keys) - 3} more" if len(keys) > 3 else ""
            raise _Refused(f"{what} {how} {', '.join(map(_shown, keys[:3]))}{more}")


_CHA_KEYS = (
    "skeleton", "observed_frames", "short_window", "filters", "kernel", "feature",
    "decoder_hidden", "dropout",
)
_DGCN_KEYS = (
    "nodes", "input_frames", "output_frames", "dct_coefficients", "width", "growth", "blocks",
    "dense", "activation", "dropout",
)
_META_KEYS = (
    "format", "format_version", "name", "model", "config", "skeleton", "input_frames",
    "output_frames", "checksum", "extra",
)


def _cha_shapes(config: dict, skeleton: Skeleton) -> dict[str, tuple[int, ...]]:
    """A CHA configuration -> its parameters' shapes (:class:`motion_core.models.cha.CHA`)."""
    _exact_keys(config, _CHA_KEYS, "the CHA config")
    if config["skeleton"] != skeleton.name:
        raise _Refused(f"config 'skeleton' is {_shown(config['skeleton'])}, not {skeleton.name}")
    observed = _whole(config["observed_frames"], "config 'observed_frames'", 1, MAX_FRAMES)
    short = _whole(config["short_window"], "config 'short_window'", 1, observed)
    kernel = _whole(config["kernel"], "config 'kernel'", 1, MAX_KERNEL)
    if kernel % 2 == 0:
        raise _Refused(f"config 'kernel' must be odd ('same' padding), not {kernel}")
    feature = _whole(config["feature"], "config 'feature'", 1, MAX_WIDTH)
    hidden = _whole(config["decoder_hidden"], "config 'decoder_hidden'", 1, MAX_WIDTH)
    _fraction(config["dropout"], "config 'dropout'")
    filters = config["filters"]
    if not isinstance(filters, list) or len(filters) != 3:
        raise _Refused(f"config 'filters' must be 3 widths, not {_shown(filters)}")
    h1, h2, h3 = (_whole(f, "config 'filters'", 1, MAX_WIDTH) for f in filters)
    levels = (
        ("h1", h1, [len(link) for link in skeleton.link_used_positions()]),
        ("h2", h2, [h1 * len(links) for links in skeleton.part_links.values()]),
        ("h3", h3, [h2 * len(parts) for parts in HALVES.values()]),
    )
    shapes = {}
    for encoder, frames in (("long_encoder", observed), ("short_encoder", short)):
        for level, width, inputs in levels:
            for node, channels in enumerate(inputs):
                shapes[f"{encoder}.{level}.{node}.conv.weight"] = (width, channels, kernel)
                shapes[f"{encoder}.{level}.{node}.conv.bias"] = (width,)
        shapes[f"{encoder}.fc.weight"] = (feature, h3 * len(HALVES) * frames)
        shapes[f"{encoder}.fc.bias"] = (feature,)
    pose = len(skeleton.used_dims)
    shapes["decoder.0.weight"], shapes["decoder.0.bias"] = (hidden, 2 * feature), (hidden,)
    shapes["decoder.2.weight"], shapes["decoder.2.bias"] = (pose, hidden), (pose,)
    return shapes


def _dgcn_shapes(config: dict, skeleton: Skeleton, space: str) -> dict[str, tuple[int, ...]]:
    """A DGCN configuration -> its parameters' shapes (:class:`motion_core.models.dgcn.DGCN`)."""
    _exact_keys(config, _DGCN_KEYS, "the DGCN config")
    nodes = len(skeleton.joint_dims) if space == "angle" else 3 * len(skeleton.joints_3d)
    _whole(config["nodes"], f"config 'nodes' ({space} model, {skeleton.name})", nodes, nodes)
    frames = _whole(config["input_frames"], "config 'input_frames'", 1, MAX_FRAMES)
    frames += _whole(config["output_frames"], "config 'output_frames'", 1, MAX_FRAMES)
    coefficients = _whole(config["dct_coefficients"], "config 'dct_coefficients'", 1, frames)
    width = _whole(config["width"], "config 'width'", 1, MAX_WIDTH)
    growth = _whole(config["growth"], "config 'growth'", 1, MAX_WIDTH)
    blocks = _whole(config["blocks"], "config 'blocks'", 0, MAX_BLOCKS)
    dense = config["dense"]
    if type(dense) is not bool:
        raise _Refused(f"config 'dense' must be true or false, not {_shown(dense)}")
    activation = config["activation"]
    if not isinstance(activation, str) or activation not in ACTIVATIONS:
        raise _Refused(
            f"config 'activation' must be one of {', '.join(ACTIVATIONS)}, not {_shown(activation)}"
        )
    _fraction(config["dropout"], "config 'dropout'")
    shapes = {}

    def graph_conv(prefix: str, inputs: int, outputs: int) -> None:
        shapes[f"{prefix}.weight"] = (inputs, outputs)
        shapes[f"{prefix}.adjacency"] = (nodes, nodes)
        shapes[f"{prefix}.bias"] = (outputs,)

    def graph_layer(prefix: str, inputs: int, outputs: int) -> None:
        graph_conv(f"{prefix}.conv", inputs, outputs)
        for statistic in ("weight", "bias", "running_mean", "running_var"):
            shapes[f"{prefix}.norm.{statistic}"] = (nodes * outputs,)

    graph_layer("first", coefficients, width)
    features, step = width, growth if dense else width
    for block in range(blocks):
        graph_layer(f"blocks.{block}.first", features, step)
        graph_layer(f"blocks.{block}.second", step, step)
        features = features + step if dense else step
    graph_conv("last", features, coefficients)
    return shapes


def _json_depth(value) -> int:
    """How deeply lists and objects nest in ``value`` (0 for a plain value), without
    recursion, so that a hostile nesting is measured before anything recurses into it."""
    deepest, pending = 0, [(value, 1)]
    while pending:
        item, depth = pending.pop()
        if isinstance(item, dict | list):
            deepest = max(deepest, depth)
            children = item.values() if isinstance(item, dict) else item
            pending.extend((child, depth + 1) for child in children)
    return deepest


def _check_meta(meta: dict) -> dict[str, tuple[tuple[int, ...], _Stored]]:
    """Parsed metadata -> every array entry it implies: key -> (shape, how it is stored)."""
    if _json_depth(meta) > MAX_JSON_DEPTH:
        raise _Refused(f"its metadata nests deeper than {MAX_JSON_DEPTH} levels")
    if meta.get("format") != FORMAT:
        raise _Refused(f"not a {FORMAT} file")
    if type(meta.get("format_version")) is not int or meta["format_version"] != FORMAT_VERSION:
        raise _Refused(
            f"format version {_shown(meta.get('format_version'))}; this runtime reads version "
            f"{FORMAT_VERSION}: {_RE_EXPORT}"
        )
    _exact_keys(meta, _META_KEYS, "its metadata")
    name, model, skeleton_name = meta["name"], meta["model"], meta["skeleton"]
    if not isinstance(name, str) or not 0 < len(name) <= 100 or not name.isprintable():
        raise _Refused(f"its name must be 1 to 100 printable characters, not {_shown(name)}")
    if model not in MODEL_KINDS:
        raise _Refused(f"unknown model kind {_shown(model)} (known: {', '.join(MODEL_KINDS)})")
    if not isinstance(skeleton_name, str) or skeleton_name not in SKELETONS:
        raise _Refused(f"unknown skeleton {_shown(skeleton_name)} (known: {', '.join(SKELETONS)})")
    checksum = meta["checksum"]
    if not isinstance(checksum, str) or not re.fullmatch("[0-9a-f]{64}", checksum):
        raise _Refused(f"its checksum must be 64 hexadecimal digits, not {_shown(checksum)}")
    config, extra = meta["config"], meta["extra"]
    if not isinstance(config, dict) or not isinstance(extra, dict):
        raise _Refused("its 'config' and 'extra' must be JSON objects")
    space = extra.get("space", SPACES[model][0])
    if space not in SPACES[model]:
        raise _Refused(f"a {model} model's space is one of {SPACES[model]}, not {_shown(space)}")
    skeleton = SKELETONS[skeleton_name]
    if model == "cha":
        shapes = _cha_shapes(config, skeleton)
        frames = (config["observed_frames"], None)  # CHA's output_frames: its training horizon
    else:
        shapes = _dgcn_shapes(config, skeleton, space)
        frames = (config["input_frames"], config["output_frames"])
    for key, implied in zip(("input_frames", "output_frames"), frames, strict=True):
        low, high = (implied, implied) if implied else (1, MAX_FRAMES)
        _whole(meta[key], f"its {key}", low, high)
    count = sum(math.prod(shape) for shape in shapes.values())
    if count > MAX_PARAMETERS:
        raise _Refused(f"its config implies {count:,} parameters (at most {MAX_PARAMETERS:,})")
    entries = {f"param.{key}": (shape, _PARAMETER) for key, shape in shapes.items()}
    entries["stats.mean"] = entries["stats.std"] = ((skeleton.frame_width,), _FLOAT64)
    entries["stats.used_dims"] = ((len(skeleton.used_dims),), _INT64)
    return entries


def parameter_shapes(
    model: str, config: dict, skeleton: str, space: str | None = None
) -> dict[str, tuple[int, ...]]:
    """The parameters a configuration implies (its torch model's state dict, less
    BatchNorm's step counts): name -> shape. ValueError for a configuration the runtime
    refuses (type, range and the caps)."""
    try:
        if model == "cha":
            return _cha_shapes(config, SKELETONS[skeleton])
        return _dgcn_shapes(config, SKELETONS[skeleton], space or SPACES["dgcn"][0])
    except _Refused as problem:
        raise ValueError(str(problem)) from None


def _check_values(key: str, array: np.ndarray, skeleton: Skeleton) -> None:
    """Refuse non-finite values and statistics the runtime cannot use."""
    if key == "stats.used_dims":
        if not np.array_equal(array, skeleton.used_dims):
            raise _Refused(f"stats.used_dims are not the {skeleton.name} skeleton's used columns")
        return
    if not np.all(np.isfinite(array)):
        raise _Refused(f"{key} holds NaN or infinite values")
    if key == "stats.std" and not np.all(array > 0):
        raise _Refused("stats.std holds zero or negative deviations")
    if key.endswith(".running_var") and not np.all(array >= 0):
        raise _Refused(f"{key} holds negative variances")


# ---- the layout ----


def content_checksum(meta: dict, arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 of ``meta`` (less ``checksum``, as sorted JSON) and of every array's key,
    dtype, shape and bytes, in key order."""
    digest = _meta_digest(meta)
    for key in sorted(arrays):
        _digest_array(digest, key, arrays[key])
    return digest.hexdigest()


def _meta_digest(meta: dict):
    unsigned = {key: value for key, value in meta.items() if key != "checksum"}
    return hashlib.sha256(json.dumps(unsigned, sort_keys=True).encode())


def _digest_array(digest, key: str, array: np.ndarray) -> None:
    array = np.asarray(array, order="C")
    digest.update(f"{key}|{array.dtype.str}|{array.shape}|".encode())
    digest.update(array.tobytes())


def _npy_header(descr: str, shape: tuple[int, ...]) -> bytes:
    """A version 1.0 ``.npy`` header, padded with spaces so the data starts 64-byte aligned."""
    text = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape!r}, }}"
    text += " " * (-(len(_NPY_MAGIC) + 2 + len(text) + 1) % 64) + "\n"
    return _NPY_MAGIC + struct.pack("<H", len(text)) + text.encode("ascii")


def npy_entry(array: np.ndarray) -> bytes:
    """An array -> the bytes of its ``.npy`` member, as :func:`save_weights` writes them."""
    array = np.asarray(array, order="C")  # (ascontiguousarray makes 0-d arrays 1-d)
    return _npy_header(array.dtype.str, array.shape) + array.tobytes()


def _local_header(name: bytes, crc: int, size: int) -> bytes:
    fields = (_ZIP_VERSION, 0, 0, 0, _DOS_DATE, crc, size, size, len(name), 0)
    return _LOCAL.pack(_LOCAL_SIGNATURE, *fields) + name


def _central_record(name: bytes, crc: int, size: int, offset: int) -> bytes:
    fields = (_ZIP_VERSION, 0, 0, 0, _DOS_DATE, crc, size, size, len(name), 0, 0, 0, 0)
    return _CENTRAL.pack(_CENTRAL_SIGNATURE, _MADE_BY, *fields, _ATTRIBUTES, offset) + name


def _end_record(count: int, directory_size: int, directory_offset: int) -> bytes:
    return _END.pack(_END_SIGNATURE, 0, 0, count, count, directory_size, directory_offset, 0)


def write_archive(path: str | Path, entries: Mapping[str, bytes]) -> Path:
    """Entries (key -> ``.npy`` bytes) -> the zip :func:`save_weights` lays out: members
    ``<key>.npy`` in key order. It writes what it is given; the checks are the caller's."""
    path = Path(path)
    directory = []
    with open(path, "wb") as handle:
        for key in sorted(entries):
            name, data = f"{key}.npy".encode("ascii"), entries[key]
            crc = zlib.crc32(data)
            directory.append(_central_record(name, crc, len(data), handle.tell()))
            handle.write(_local_header(name, crc, len(data)) + data)
        start = handle.tell()
        handle.write(b"".join(directory))
        handle.write(_end_record(len(directory), handle.tell() - start, start))
    return path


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
    (the runtime and :func:`motion_core.export.torch_model_from_weights` then both run
    the rounded values, so they still agree). Raises ValueError, writing nothing, for
    content :func:`load_weights` would refuse."""
    if np.dtype(param_dtype) not in (np.float32, np.float16):
        raise ValueError(f"parameters are stored as float32 or float16, not {param_dtype}")
    stored = np.dtype(param_dtype).newbyteorder("<")
    arrays = {f"param.{key}": np.asarray(value, stored) for key, value in params.items()}
    arrays["stats.mean"] = np.asarray(mean, "<f8")
    arrays["stats.std"] = np.asarray(std, "<f8")
    arrays["stats.used_dims"] = np.asarray(used_dims, "<i8")
    meta = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "name": name, "model": model,
        "config": config, "skeleton": skeleton, "input_frames": input_frames,
        "output_frames": output_frames, "checksum": "0" * 64, "extra": extra or {},
    }
    path = Path(path)
    try:
        expected = _check_meta(meta)
        _exact_keys(arrays, expected, "the parameters")
        for key, array in arrays.items():
            if array.shape != expected[key][0]:
                raise _Refused(f"{key} is {array.shape}; the config implies {expected[key][0]}")
            _check_values(key, array, SKELETONS[skeleton])
    except _Refused as problem:
        raise ValueError(f"cannot write {path}: {problem}") from None
    meta["checksum"] = content_checksum(meta, arrays)
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_archive(path, {key: npy_entry(array) for key, array in arrays.items()})


# ---- reading ----


class _Entry(NamedTuple):
    name: bytes  # the member's name in the zip
    offset: int  # of its local header
    size: int
    crc: int


def _read_directory(handle, file_size: int) -> dict[str, _Entry]:
    """The zip's directory, checked to be the one this format writes: key -> entry."""
    if file_size < _END.size:
        raise _Refused(f"{file_size} bytes: too short for a zip archive")
    handle.seek(file_size - _END.size)
    end = handle.read(_END.size)
    _, _, _, count, _, directory_size, directory_offset, _ = _END.unpack(end)
    if (
        end != _end_record(count, directory_size, directory_offset)
        or directory_offset + directory_size != file_size - _END.size
    ):
        raise _Refused(
            "its zip end record is not the one this format writes (damaged, truncated, "
            f"appended to, or from an older release: {_RE_EXPORT})"
        )
    if count > _MAX_ENTRIES or directory_size > count * (_CENTRAL.size + _MAX_NAME_BYTES):
        raise _Refused(f"its zip directory lists {count} entries in {directory_size:,} bytes")
    handle.seek(directory_offset)
    directory = handle.read(directory_size)
    entries, at, next_offset, last_key = {}, 0, 0, ""
    for _ in range(count):
        record = directory[at : at + _CENTRAL.size]
        if len(record) < _CENTRAL.size:
            raise _Refused("its zip directory ends inside a record")
        fields = _CENTRAL.unpack(record)
        method, crc, size, name_length, offset = (fields[i] for i in (4, 7, 8, 10, 16))
        name = directory[at + _CENTRAL.size : at + _CENTRAL.size + name_length]
        at += _CENTRAL.size + name_length
        if record + name != _central_record(name, crc, size, offset):
            problem = (
                "is compressed, as in format version 1"
                if method
                else "is not recorded as this format writes it"
            )
            raise _Refused(f"zip member {_shown(name.decode('latin-1'))} {problem}: {_RE_EXPORT}")
        if not (name.isascii() and name.endswith(b".npy")):
            raise _Refused(f"zip member {_shown(name.decode('latin-1'))} is not a .npy entry")
        key = name.decode("ascii").removesuffix(".npy")
        if key <= last_key:
            raise _Refused(f"zip member {key!r} is out of order or repeated")
        if offset != next_offset:
            raise _Refused(f"zip member {key!r} does not start where the one before it ends")
        entries[key], last_key = _Entry(name, offset, size, crc), key
        next_offset = offset + _LOCAL.size + len(name) + size
    if at != directory_size or next_offset != directory_offset:
        raise _Refused("its zip directory does not account for every byte of the file")
    return entries


def _read_entry(handle, key: str, entry: _Entry, shape: tuple, stored: _Stored) -> np.ndarray:
    """One member, its headers, dtype, shape and size checked before its data is read."""
    handle.seek(entry.offset)
    if handle.read(_LOCAL.size + len(entry.name)) != _local_header(
        entry.name, entry.crc, entry.size
    ):
        raise _Refused(f"the local zip header of {key!r} disagrees with the zip directory")
    prefix = handle.read(len(_NPY_MAGIC) + 2)
    if len(prefix) < len(_NPY_MAGIC) + 2 or not prefix.startswith(_NPY_MAGIC):
        raise _Refused(f"{key!r} is not a version 1.0 .npy array")
    (header_length,) = struct.unpack("<H", prefix[len(_NPY_MAGIC) :])
    text = handle.read(min(header_length, _MAX_NPY_HEADER))
    match = _NPY_HEADER.fullmatch(text.decode("ascii")) if text.isascii() else None
    if match is None or header_length > _MAX_NPY_HEADER:
        raise _Refused(f"{key!r} has a malformed .npy header")
    descr, fortran_order, dims = match.groups()
    if not re.fullmatch(stored.pattern, descr):
        raise _Refused(f"{key} is stored as {_shown(descr)}; it must be {stored.description}")
    found = tuple(int(d) for d in dims.replace(" ", "").split(",") if d)
    if found != shape:
        raise _Refused(f"{key} is {found}; its config implies {shape}")
    header = prefix + text
    if fortran_order != "False" or header != _npy_header(descr, found):
        raise _Refused(f"{key!r} has a .npy header other than the one this format writes")
    dtype = np.dtype(descr)  # matched the entry's accepted descriptors
    if dtype.itemsize > stored.itemsize:
        raise _Refused(f"{key} holds {dtype.itemsize:,}-byte items, more than {stored.itemsize:,}")
    nbytes = dtype.itemsize * math.prod(found)
    if len(header) + nbytes != entry.size:
        raise _Refused(
            f"{key!r} holds {entry.size:,} bytes; a {descr} array of {found} takes "
            f"{len(header) + nbytes:,}"
        )
    data = handle.read(nbytes)
    if len(data) != nbytes or zlib.crc32(data, zlib.crc32(header)) != entry.crc:
        raise _Refused(f"{key!r} fails its CRC: the file is damaged")
    return np.frombuffer(data, dtype).reshape(found)


def _read_meta(handle, entries: dict[str, _Entry]) -> tuple[dict, dict]:
    """The ``meta`` entry -> (the metadata, the entries it implies), its JSON checked to be
    what save_weights writes."""
    if "meta" not in entries:
        raise _Refused("no 'meta' entry: not a motion-continuation weights file")
    array = _read_entry(handle, "meta", entries["meta"], (), _TEXT)
    try:
        text = array.tobytes().decode("utf-32-le")
        meta = json.loads(text)
    except UnicodeDecodeError:
        raise _Refused("its 'meta' entry is not text") from None
    except RecursionError:
        raise _Refused("its 'meta' entry nests too deeply") from None
    except ValueError as error:  # json.JSONDecodeError, or an integer past Python's digit limit
        raise _Refused(f"its 'meta' entry is not valid JSON ({error})") from None
    if not isinstance(meta, dict):
        raise _Refused("its 'meta' entry is not a JSON object")
    expected = _check_meta(meta)  # bounds the nesting before json.dumps recurses into it
    if json.dumps(meta, sort_keys=True) != text:
        raise _Refused("its metadata is not the JSON this format writes (edited by hand?)")
    return meta, expected


def _read_weights(handle, file_size: int) -> tuple[dict, dict[str, np.ndarray]]:
    if file_size > MAX_FILE_BYTES:
        raise _Refused(f"{file_size:,} bytes: larger than any weights file ({MAX_FILE_BYTES:,})")
    entries = _read_directory(handle, file_size)
    meta, expected = _read_meta(handle, entries)
    _exact_keys(set(entries) - {"meta"}, expected, "the file")
    skeleton = SKELETONS[meta["skeleton"]]
    digest, arrays = _meta_digest(meta), {}
    for key in sorted(expected):
        array = _read_entry(handle, key, entries[key], *expected[key])
        _check_values(key, array, skeleton)
        _digest_array(digest, key, array)
        arrays[key] = array.astype(np.float32 if key.startswith("param.") else array.dtype)
    if digest.hexdigest() != meta["checksum"]:
        raise _Refused("checksum mismatch: the file was altered or damaged")
    return meta, arrays


def load_weights(path: str | Path) -> Weights:
    """Read and check a weights file. Raises :class:`WeightsError`, naming the file and
    the problem, for any content; holds at most three times the file's size plus 4 MiB."""
    path = Path(path)
    if not path.is_file():  # also keeps a FIFO from blocking the read
        raise WeightsError(path, "no such file")
    try:
        with open(path, "rb") as handle:
            meta, arrays = _read_weights(handle, os.fstat(handle.fileno()).st_size)
    except _Refused as problem:
        raise WeightsError(path, str(problem)) from None
    except OSError as error:
        raise WeightsError(path, f"cannot be read ({error.strerror or error})") from None
    params = {k.removeprefix("param."): v for k, v in arrays.items() if k.startswith("param.")}
    return Weights(
        path, meta, arrays["stats.mean"], arrays["stats.std"], arrays["stats.used_dims"], params
    )
