"""load_weights against altered and hostile files. Over a thousand are made from small valid
files of every model kind; each must be refused with a WeightsError that names the file
and, where the case plants a known problem (content re-signed, so that only the deeper
checks can refuse it), names that problem. The loader's peak memory is measured for each
and held to the bound motion_core/runtime/weights.py states."""

import io
import json
import os
import re
import struct
import tracemalloc
import zipfile
import zlib
from collections import Counter

import numpy as np
import pytest

from motion_core import runtime
from motion_core.runtime.weights import (
    MAX_FILE_BYTES,
    MAX_FRAMES,
    MAX_META_CHARS,
    WeightsError,
    content_checksum,
    load_weights,
    npy_entry,
    parameter_shapes,
    save_weights,
    write_archive,
)
from motion_core.skeleton import get_skeleton

# name -> (model, skeleton, space, stored dtype): both kinds, both skeletons, both dtypes
SMALL_MODELS = {
    "cha-h36m": ("cha", "h36m", "pose", np.float32),
    "cha-cmu-half": ("cha", "cmu", "pose", np.float16),
    "dgcn-h36m": ("dgcn", "h36m", "angle", np.float32),
    "dgcn3d-cmu-half": ("dgcn", "cmu", "3d", np.float16),
}
PARAMETER_DTYPES = ("<f4", "<f2")


def memory_bound(size: int) -> int:
    """weights.py's stated bound on load_weights' peak: three times the file, plus 4 MiB."""
    return 3 * size + 4 * 2**20


def small_config(model: str, skeleton: str, space: str) -> dict:
    if model == "cha":
        return {
            "skeleton": skeleton, "observed_frames": 6, "short_window": 3,
            "filters": [2, 3, 2], "kernel": 3, "feature": 4, "decoder_hidden": 4,
            "dropout": 0.2,
        }
    bones = get_skeleton(skeleton)
    return {
        "nodes": len(bones.joint_dims) if space == "angle" else 3 * len(bones.joints_3d),
        "input_frames": 4, "output_frames": 3, "dct_coefficients": 5, "width": 4,
        "growth": 3, "blocks": 1, "dense": space == "angle",
        "activation": "leaky_relu" if space == "angle" else "tanh", "dropout": 0.5,
    }


def small_weights(path, name: str, seed: int = 0):
    """One of SMALL_MODELS with random parameters and statistics, written by save_weights."""
    model, skeleton, space, dtype = SMALL_MODELS[name]
    config = small_config(model, skeleton, space)
    rng = np.random.default_rng(seed)
    params = {}
    for key, shape in parameter_shapes(model, config, skeleton, space).items():
        variance = key.endswith("running_var")
        params[key] = rng.uniform(0.5, 2.0, shape) if variance else rng.normal(0, 0.3, shape)
    bones = get_skeleton(skeleton)
    return save_weights(
        path, name=name, model=model, config=config, skeleton=skeleton,
        input_frames=config.get("observed_frames", config.get("input_frames")),
        output_frames=config.get("output_frames", 10),
        mean=rng.normal(0, 1, bones.frame_width), std=rng.uniform(0.5, 2, bones.frame_width),
        used_dims=bones.used_dims, params=params, param_dtype=dtype,
        extra={"space": space, "notes": "a small model for the fuzz test"},
    )


def stored_content(path) -> tuple[dict, dict[str, np.ndarray]]:
    """A weights file's metadata and its arrays as stored, read with plain numpy."""
    with np.load(path, allow_pickle=False) as archive:
        arrays = {key: archive[key] for key in archive.files}
    return json.loads(str(arrays.pop("meta"))), arrays


class Forger:
    """Writes content in the canonical layout, re-signed (its checksum recomputed, so that
    only the deeper checks can refuse it) or with the checksum it came with."""

    def __init__(self, scratch):
        self.scratch = scratch

    def __call__(self, meta, arrays, *, sign=True, text=None, entries=None) -> bytes:
        meta = dict(meta)
        if sign:
            meta["checksum"] = content_checksum(meta, arrays)
        members = {key: npy_entry(array) for key, array in arrays.items()}
        text = json.dumps(meta, sort_keys=True) if text is None else text
        members["meta"] = npy_entry(np.array(text))
        members.update(entries or {})
        return write_archive(self.scratch, members).read_bytes()


def with_value(meta: dict, field: str, value) -> dict:
    """A copy of ``meta`` with ``field`` (``config.kernel`` for a nested one) set."""
    meta = json.loads(json.dumps(meta))
    *parents, leaf = field.split(".")
    target = meta
    for parent in parents:
        target = target[parent]
    target[leaf] = value
    return meta


def zip_regions(blob: bytes) -> dict[str, list[tuple[int, int]]]:
    """Byte ranges of a weights file: local headers, .npy headers, array data, the zip
    directory and its end record."""
    regions = {"local header": [], "npy header": [], "data": []}
    for info in zipfile.ZipFile(io.BytesIO(blob)).infolist():
        start = info.header_offset + 30 + len(info.filename)
        header = 10 + struct.unpack_from("<H", blob, start + 8)[0]
        regions["local header"].append((info.header_offset, start))
        regions["npy header"].append((start, start + header))
        if info.file_size > header:
            regions["data"].append((start + header, start + info.file_size))
    directory = struct.unpack_from("<I", blob, len(blob) - 6)[0]
    regions["directory"] = [(directory, len(blob) - 22)]
    regions["end record"] = [(len(blob) - 22, len(blob))]
    return regions


# Where a member's fields sit in its local header and in its directory record (APPNOTE 4.3).
LOCAL_FIELDS = {
    "flags": (6, "<H"), "method": (8, "<H"), "crc": (14, "<I"), "compressed": (18, "<I"),
    "size": (22, "<I"),
}
DIRECTORY_FIELDS = {
    "flags": (8, "<H"), "method": (10, "<H"), "crc": (16, "<I"), "compressed": (20, "<I"),
    "size": (24, "<I"), "offset": (42, "<I"),
}


def patched(blob: bytes, key: str, where=("local", "directory"), **fields) -> bytes:
    """Set zip header fields of member ``key`` in its local header and/or directory record."""
    name = f"{key}.npy".encode()
    data = bytearray(blob)
    records = {
        "local": (blob.index(name) - 30, LOCAL_FIELDS),
        "directory": (blob.rindex(name) - 46, DIRECTORY_FIELDS),
    }
    for place in where:
        start, layout = records[place]
        for field, value in fields.items():
            if field in layout:
                at, form = layout[field]
                struct.pack_into(form, data, start + at, value)
    return bytes(data)


def deflated_zeros(mebibytes: int) -> bytes:
    """A raw deflate stream of ``mebibytes`` MiB of zeros, about 1 KB a MiB: after a full
    flush every MiB compresses to the same bytes, so one is compressed and repeated."""
    compressor = zlib.compressobj(9, zlib.DEFLATED, -15)
    one = compressor.compress(bytes(2**20)) + compressor.flush(zlib.Z_FULL_FLUSH)
    return one * mebibytes + compressor.flush()


BOMB = deflated_zeros(1024)  # 1 GiB of zeros in about 1 MB


class _Unseekable(io.RawIOBase):
    """A write-only stream: zipfile then follows each member with a data descriptor."""

    def __init__(self):
        self.chunks = []

    def writable(self):
        return True

    def write(self, data):
        self.chunks.append(bytes(data))
        return len(data)


def other_writers(meta: dict, arrays: dict) -> list[bytes]:
    """The same content as other zip writers lay it out: none is the canonical layout."""
    text = np.array(json.dumps(meta, sort_keys=True))
    members = {f"{key}.npy": npy_entry(array) for key, array in arrays.items()}
    members["meta.npy"] = npy_entry(text)
    blobs = []
    for save in (np.savez, np.savez_compressed):
        buffer = io.BytesIO()
        save(buffer, meta=text, **arrays)
        blobs.append(buffer.getvalue())
    for compression, comment, extra in (
        (zipfile.ZIP_STORED, b"", b""),
        (zipfile.ZIP_DEFLATED, b"", b""),
        (zipfile.ZIP_STORED, b"a comment", b""),
        (zipfile.ZIP_STORED, b"", b"\xfe\xca\0\0"),
    ):
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", compression) as archive:
            archive.comment = comment
            for name in sorted(members):
                info = zipfile.ZipInfo(name, (1980, 1, 1, 0, 0, 0))
                info.compress_type, info.extra = compression, extra
                archive.writestr(info, members[name])
        blobs.append(buffer.getvalue())
    stream = _Unseekable()
    with zipfile.ZipFile(stream, "w") as archive:
        for name in sorted(members):
            with archive.open(name, "w", force_zip64=True) as member:
                member.write(members[name])
    blobs.append(b"".join(stream.chunks))
    return blobs


# ---- the cases: each function -> [(the problem the loader must name, or None, bytes)] ----


def damaged_bytes(blob, meta, arrays, forge, rng):
    cuts = [0, 1, 21, 22, 23, len(blob) - 23, len(blob) - 22, len(blob) - 1]
    cases = [(None, blob[:cut]) for cut in [*cuts, *rng.integers(1, len(blob) - 1, 20)]]
    for spans in zip_regions(blob).values():  # every region of the file
        for _ in range(10):
            start, end = spans[rng.integers(len(spans))]
            damaged = bytearray(blob)
            damaged[rng.integers(start, end)] ^= int(rng.integers(1, 256))
            cases.append((None, bytes(damaged)))
    for _ in range(8):
        damaged = bytearray(blob)
        for at in rng.integers(0, len(blob), 3):
            damaged[at] ^= 0xFF
        cases.append((None, bytes(damaged)))
    for _ in range(6):
        at, count = int(rng.integers(0, len(blob))), int(rng.integers(1, 17))
        cases.append((None, blob[:at] + rng.bytes(count) + blob[at:]))
        cases.append((None, blob[:at] + blob[at + count :]))
    for junk in (b"\0", bytes(22), rng.bytes(1000)):
        cases += [("end record", blob + junk), (None, junk + blob)]
    return cases


def zip_members(blob, meta, arrays, forge, rng):
    params = sorted(key for key in arrays if key.startswith("param."))
    matrices = [key for key in params if arrays[key].ndim >= 2]
    cases = []
    for key in ("stats.mean", "stats.std", "stats.used_dims", params[0], params[-1]):
        rest = {k: v for k, v in arrays.items() if k != key}
        cases += [("lacks", forge(meta, rest)), (None, forge(meta, rest, sign=False))]
    write_archive(forge.scratch, {key: npy_entry(value) for key, value in arrays.items()})
    cases.append(("no 'meta' entry", forge.scratch.read_bytes()))
    cases.append(("not a version 1.0", forge(meta, arrays, entries={"meta": b""})))
    for extra_key in ("param.extra", "stats.extra", "zz"):
        more = {**arrays, extra_key: np.zeros(3, np.float32)}
        cases.append(("has unknown", forge(meta, more)))
    first = matrices[0]
    for replaced in (arrays[first][::-1].copy(), arrays[first] + 1):
        cases.append(("checksum mismatch", forge(meta, {**arrays, first: replaced}, sign=False)))
    twins = [(a, b) for a in params for b in params if a < b and len(a) == len(b)]
    for earlier, later in twins[:2]:  # a name repeated, or members out of order
        renamed = blob.replace(f"{later}.npy".encode(), f"{earlier}.npy".encode())
        cases.append(("out of order", renamed))
    cases.append(("not a .npy", blob.replace(b"meta.npy", b"meta.txt")))
    cases.append(("not a .npy", blob.replace(b"meta.npy", b"meta\xff.np")))
    for written in other_writers(meta, arrays):
        cases.append(("not recorded|compressed|end record", written))
    return cases


def zip_headers(blob, meta, arrays, forge, rng):
    params = sorted(key for key in arrays if key.startswith("param."))
    cases = []
    for key in ("meta", params[0]):
        for fields in (
            {"size": 0xFFFFFFFF, "compressed": 0xFFFFFFFF},
            {"size": 2**31, "compressed": 2**31},
            {"size": 2**30},
        ):
            for where in (("local", "directory"), ("directory",), ("local",)):
                cases.append((None, patched(blob, key, where, **fields)))
        for method in (8, 12, 14, 99):
            cases.append(("compressed", patched(blob, key, method=method)))
        for flags in (1, 8, 0x800):
            cases.append(("not recorded", patched(blob, key, flags=flags)))
        for crc in (0, 0xFFFFFFFF):  # the same wrong CRC in both records
            cases.append(("fails its CRC", patched(blob, key, crc=crc)))
    first_offset = blob.index(f"{params[0]}.npy".encode()) - 30
    overlapping = patched(blob, params[1], ("directory",), offset=first_offset)
    cases.append(("does not start", overlapping))
    for count in (0, 1, 65535):  # the end record's two entry counts
        counted = blob[:-14] + struct.pack("<HH", count, count) + blob[-10:]
        cases.append(("end record|directory", counted))
    cases.append(("end record", blob[:-2] + b"\x05\x00hello"))
    return cases


def zip_bombs(blob, meta, arrays, forge, rng):
    key = sorted(key for key in arrays if key.startswith("param."))[0]
    stored_bomb = forge(meta, arrays, entries={key: BOMB})
    bomb = patched(stored_bomb, key, method=8, size=2**30)  # 1 GiB deflated into 1 MB
    return [
        ("compressed", bomb),
        ("not recorded", patched(bomb, key, method=0)),
        ("not a version 1.0", stored_bomb),
        ("compressed", patched(forge(meta, arrays, entries={"meta": BOMB}), "meta", method=8,
                               size=2**30)),
    ]


def meta_edited_keeping_the_checksum(blob, meta, arrays, forge, rng):
    other_model = {"cha": "dgcn", "dgcn": "cha"}[meta["model"]]
    other_skeleton = {"h36m": "cmu", "cmu": "h36m"}[meta["skeleton"]]
    other_space = {"pose": "angle", "angle": "3d", "3d": "angle"}[meta["extra"]["space"]]
    edits = [
        ("name", "renamed"), ("extra.notes", "edited"), ("extra.space", other_space),
        ("input_frames", meta["input_frames"] + 1), ("output_frames", meta["output_frames"] + 1),
        ("config.dropout", 0.1), ("skeleton", other_skeleton), ("model", other_model),
        ("format_version", 1), ("checksum", "0" * 64),
    ]
    for key, value in meta["config"].items():
        if isinstance(value, bool):
            edits.append((f"config.{key}", not value))
        elif isinstance(value, int):
            edits.append((f"config.{key}", value + 1))
    cases = [(None, forge(with_value(meta, field, value), arrays, sign=False))
             for field, value in edits]
    consistent = ("name", "renamed"), ("extra.notes", "edited"), ("checksum", "0" * 64)
    for field, value in consistent:  # still a file like any other, but for its checksum
        edited = forge(with_value(meta, field, value), arrays, sign=False)
        cases.append(("checksum mismatch", edited))
    return cases


def bad_meta_values(meta: dict) -> list[tuple[str, object, str]]:
    """(field, value, the problem the loader must name) for re-signed metadata."""
    model = meta["model"]
    other_skeleton = {"h36m": "cmu", "cmu": "h36m"}[meta["skeleton"]]
    cases = [
        ("format", "something-else", "not a motion-continuation"),
        ("format_version", 1, "format version 1"),
        ("format_version", 99, "format version 99"),
        ("format_version", 2.0, "format version 2.0"),
        ("format_version", "2", "format version '2'"),
        ("format_version", True, "format version True"),
        ("format_version", None, "format version None"),
        ("name", "", "name"), ("name", "x" * 101, "name"), ("name", "two\nlines", "name"),
        ("name", 5, "name"), ("name", ["cha"], "name"),
        ("model", "transformer", "unknown model kind 'transformer'"),
        ("model", "CHA", "unknown model kind"), ("model", None, "unknown model kind"),
        ("model", {"cha": "dgcn", "dgcn": "cha"}[model], "config|space"),
        ("skeleton", "smpl", "unknown skeleton 'smpl'"), ("skeleton", 7, "unknown skeleton"),
        ("skeleton", ["h36m"], "unknown skeleton"), ("skeleton", other_skeleton, "skeleton|nodes"),
        ("input_frames", 30000, "input_frames"), ("input_frames", 0, "input_frames"),
        ("input_frames", "6", "input_frames"), ("input_frames", 6.0, "input_frames"),
        ("output_frames", 30000, "output_frames"), ("output_frames", -1, "output_frames"),
        ("output_frames", None, "output_frames"), ("output_frames", True, "output_frames"),
        ("extra", [], "JSON objects"), ("extra", "notes", "JSON objects"),
        ("config", [], "JSON objects"), ("config", None, "JSON objects"),
        ("extra.space", 5, "space"), ("extra.space", "pose" if model == "dgcn" else "3d", "space"),
        ("evil", 1, "has unknown 'evil'"), ("config.evil", 1, "has unknown 'evil'"),
        ("config.dropout", 1.0, "dropout"), ("config.dropout", -0.1, "dropout"),
        ("config.dropout", float("nan"), "dropout"), ("config.dropout", "0.2", "dropout"),
        ("config.dropout", True, "dropout"),
    ]
    if model == "cha":
        return cases + [
            ("config.observed_frames", 0, "observed_frames"),
            ("config.observed_frames", MAX_FRAMES + 1, "observed_frames"),
            ("config.observed_frames", 30000, "observed_frames"),
            ("config.observed_frames", 6.0, "observed_frames"),
            ("config.observed_frames", 7, "input_frames"),
            ("config.short_window", 0, "short_window"),
            ("config.short_window", 7, "short_window"),
            ("config.short_window", 4, "config implies"),
            ("config.kernel", 0, "kernel"), ("config.kernel", 4, "odd"),
            ("config.kernel", 11, "kernel"), ("config.kernel", 3.0, "kernel"),
            ("config.kernel", 5, "config implies"),
            ("config.filters", [], "filters"), ("config.filters", [2, 3], "filters"),
            ("config.filters", [2, 3, 2, 2], "filters"), ("config.filters", [0, 3, 2], "filters"),
            ("config.filters", [2, 3, 5000], "filters"), ("config.filters", ["2", 3, 2], "filters"),
            ("config.filters", [[2], 3, 2], "filters"), ("config.filters", "232", "filters"),
            ("config.filters", [3, 3, 2], "config implies"),
            ("config.filters", [1024, 1024, 1024], "parameters"),
            ("config.feature", 0, "feature"), ("config.feature", 5000, "feature"),
            ("config.decoder_hidden", -4, "decoder_hidden"),
            ("config.skeleton", "smpl", "config 'skeleton'"),
        ]
    nodes = meta["config"]["nodes"]
    return cases + [
        ("config.nodes", nodes - 1, "nodes"), ("config.nodes", float(nodes), "nodes"),
        ("config.nodes", str(nodes), "nodes"), ("config.nodes", True, "nodes"),
        ("config.input_frames", 0, "input_frames"),
        ("config.input_frames", MAX_FRAMES + 1, "input_frames"),
        ("config.output_frames", 30000, "output_frames"),
        ("config.dct_coefficients", 0, "dct_coefficients"),
        ("config.dct_coefficients", 8, "dct_coefficients"),
        ("config.dct_coefficients", 5.5, "dct_coefficients"),
        ("config.width", 0, "width"), ("config.width", 2000, "width"),
        ("config.width", 5, "config implies"), ("config.width", 1024, "config implies"),
        ("config.growth", 0, "growth"),
        ("config.blocks", -1, "blocks"), ("config.blocks", 33, "blocks"),
        ("config.blocks", 1000, "blocks"), ("config.blocks", 2, "lacks"),
        ("config.blocks", 0, "has unknown"),
        ("config.dense", "yes", "dense"), ("config.dense", 1, "dense"),
        ("config.dense", None, "dense"),
        ("config.dense", not meta["config"]["dense"], "config implies"),
        ("config.activation", "relu", "activation"), ("config.activation", ["tanh"], "activation"),
    ]


def meta_resigned_with_bad_values(blob, meta, arrays, forge, rng):
    cases = [(problem, forge(with_value(meta, field, value), arrays))
             for field, value, problem in bad_meta_values(meta)]
    for bad in ("G" * 64, 5, None):  # a checksum that is no SHA-256: nothing to re-sign
        edited = forge(with_value(meta, "checksum", bad), arrays, sign=False)
        cases.append(("64 hexadecimal", edited))
    for key in ("extra", "config", "name", "format"):
        without = {k: v for k, v in meta.items() if k != key}
        cases.append(("lacks|not a motion-continuation", forge(without, arrays)))
    return cases


def meta_text(blob, meta, arrays, forge, rng):
    text = json.dumps(meta, sort_keys=True)
    texts = [
        ("", "not valid JSON"), ("{", "not valid JSON"), ("null", "not a JSON object"),
        ("[]", "not a JSON object"), ('"weights"', "not a JSON object"), ("5", "JSON object"),
        ("NaN", "JSON object"), (text[:-1], "not valid JSON"), (text + " ", "not the JSON"),
        (" " + text, "not the JSON"), (json.dumps(meta, sort_keys=True, indent=1), "not the JSON"),
        (json.dumps(dict(reversed(meta.items()))), "not the JSON"),
        ('{"name": "x", ' + text[1:], "not the JSON"), (text.replace('"', "'"), "not valid JSON"),
        ("\ufeff" + text, "not valid JSON"), ("1" * 5000, "not valid JSON"),
        ("[" * 5000 + "]" * 5000, "nests too deeply"),
        ('{"a": ' * 2000 + "1" + "}" * 2000, "nests too deeply"),
        ("[" * 600 + "]" * 600, "not a JSON object"),
        ("[" + "[], " * 3000 + "[]]", "not a JSON object"),
        (text[:-1] + ', "deep": ' + "[" * 40 + "]" * 40 + "}", "nests deeper"),
        (text[:-1] + ', "long": "' + "x" * MAX_META_CHARS + '"}', "more than"),
        (text[:-1] + ', "long": "' + "x" * 4 * MAX_META_CHARS + '"}', "more than"),
    ]
    cases = [(problem, forge(meta, arrays, text=bad, sign=False)) for bad, problem in texts]
    for raw in (b"\xff\xff\xff\xff", b"\x00\xd8\x00\x00", b"{\0\0\0\0\0\x11\0"):
        codes = np.frombuffer(raw, f"<U{len(raw) // 4}").reshape(())
        cases.append(("not text", forge(meta, arrays, entries={"meta": npy_entry(codes)})))
    nested = json.loads("[" * 600 + "]" * 600)
    for field in ("extra.deep", "format_version", "config.filters"):
        cases.append(("nests deeper", forge(with_value(meta, field, nested), arrays)))
    return cases


def stored_dtypes(blob, meta, arrays, forge, rng):
    params = sorted(key for key in arrays if key.startswith("param."))
    numeric = ["<i1", "<u1", "<i2", "<i4", "<i8", "<f8", "<c8", "<c16", "|b1", ">f4", ">f8",
               "<f4", "<f2"]
    cases = []
    for key in (params[0], "stats.std", "stats.used_dims"):
        array = arrays[key]
        accepted = PARAMETER_DTYPES if key.startswith("param.") else (array.dtype.str,)
        changed = [array.astype(dtype) for dtype in numeric if dtype not in accepted]
        changed += [array.astype(object), array.astype("S8"), array.astype("<U8"),
                    array.astype("<i8").astype("<M8[s]"), np.zeros(array.shape, "V4")]
        cases += [("stored as", forge(meta, {**arrays, key: other})) for other in changed]
        structured = np.zeros(array.shape, [("a", "<f4")])
        cases.append(("stored as", forge(meta, {**arrays, key: structured})))
    as_bytes = npy_entry(np.array(json.dumps(meta, sort_keys=True).encode()))
    cases.append(("stored as", forge(meta, arrays, entries={"meta": as_bytes})))
    return cases


def bad_values(blob, meta, arrays, forge, rng):
    params = sorted(key for key in arrays if key.startswith("param."))
    cases = []
    for key in (params[0], params[-2], "stats.mean", "stats.std"):
        for bad in (np.nan, np.inf, -np.inf):
            changed = arrays[key].copy()
            changed.flat[rng.integers(changed.size)] = bad
            cases.append(("NaN or infinite", forge(meta, {**arrays, key: changed})))
    for bad in (0.0, -0.0, -1.0):
        changed = arrays["stats.std"].copy()
        changed[rng.integers(changed.size)] = bad
        cases.append(("zero or negative", forge(meta, {**arrays, "stats.std": changed})))
    for key in [key for key in params if key.endswith("running_var")][:2]:
        changed = arrays[key].copy()
        changed[0] = -0.5
        cases.append(("negative variances", forge(meta, {**arrays, key: changed})))
    return cases


def bad_used_dims(blob, meta, arrays, forge, rng):
    used, width = arrays["stats.used_dims"], arrays["stats.mean"].shape[0]
    changed = []
    for index, value in ((-1, width), (-1, 10**6), (-1, 2**62), (0, -1), (1, used[0])):
        one = used.copy()
        one[index] = value
        changed.append(one)
    changed += [used[::-1].copy(), used + 1, np.roll(used, 1), used[:-1],
                np.append(used, width - 1), used.reshape(1, -1)]
    return [("used_dims", forge(meta, {**arrays, "stats.used_dims": one})) for one in changed]


def bad_shapes(blob, meta, arrays, forge, rng):
    key = next(
        key for key in sorted(arrays)
        if key.startswith("param.") and arrays[key].ndim >= 2
        and arrays[key].shape[0] != arrays[key].shape[-1]
    )  # not square: its transpose has another shape
    matrix, width = arrays[key], arrays["stats.mean"].shape[0]
    changed = [(key, matrix.T.copy()), (key, matrix.reshape(-1)), (key, matrix[None]),
               (key, matrix[..., :-1].copy()), (key, matrix.reshape(-1)[:0]),
               (key, matrix.reshape(-1)[0]), ("stats.mean", np.zeros(width + 18)),
               ("stats.std", np.ones(width - 1)), ("stats.mean", np.zeros(()))]
    cases = [("config implies", forge(meta, {**arrays, name: one})) for name, one in changed]
    as_list = npy_entry(np.array([json.dumps(meta, sort_keys=True)]))
    cases.append((r"meta is \(1,\)", forge(meta, arrays, entries={"meta": as_list})))
    return cases


def npy_headers(blob, meta, arrays, forge, rng):
    """.npy headers other than the canonical one, the zip's CRC recomputed."""
    key = next(key for key in sorted(arrays) if key.startswith("param."))
    entry = npy_entry(arrays[key])
    length = 10 + struct.unpack_from("<H", entry, 8)[0]
    header, body = entry[:length], entry[length:]
    text = header[10:].decode("ascii")

    def rebuilt(new: str, magic=b"\x93NUMPY\x01\x00") -> bytes:
        return magic + struct.pack("<H", len(new)) + new.encode("latin-1") + body

    variants = [
        (rebuilt(text[:-1] + " " * 64 + "\n"), "other than"),
        (rebuilt(text.replace("False", "True").replace("\n", " \n")), "other than"),
        (rebuilt(text.replace(", ", ",", 1)), "malformed"),
        (rebuilt(text.replace("'", '"')), "malformed"),
        (rebuilt(text.replace("False", "false")), "malformed"),
        (rebuilt(text[:-2] + "\xe9\n"), "malformed"),
        (rebuilt(text, magic=b"\x93NUMPZ\x01\x00"), "not a version 1.0"),
        (b"\x93NUMPY\x02\x00" + struct.pack("<I", len(text)) + header[10:] + body,
         "not a version 1.0"),
        (header[:8] + struct.pack("<H", 5000) + header[10:] + body, "malformed"),
        (header[:8] + struct.pack("<H", 0) + header[10:] + body, "malformed"),
        (entry + b"\0\0\0\0", "holds"), (entry[:-4], "holds"), (header, "holds"),
    ]
    return [(problem, forge(meta, arrays, entries={key: one})) for one, problem in variants]


CATEGORIES = {
    "truncated, flipped, spliced bytes": damaged_bytes,
    "zip members removed, added, replaced, renamed; other writers": zip_members,
    "zip headers: huge declared sizes, methods, flags, overlaps": zip_headers,
    "zip bombs": zip_bombs,
    "meta edited, old checksum": meta_edited_keeping_the_checksum,
    "meta re-signed with bad values (version, skeleton, kind, config)": (
        meta_resigned_with_bad_values
    ),
    "meta text: invalid JSON, not canonical, nested deeply, too long": meta_text,
    "dtypes (int8, complex, object, ...)": stored_dtypes,
    "NaN, inf, zero std, negative variance": bad_values,
    "used_dims out of range or wrong": bad_used_dims,
    "shapes the config does not imply": bad_shapes,
    ".npy headers": npy_headers,
}


def not_weights_files(folder, rng) -> list:
    """Paths that hold no weights file at all, written into ``folder``: odd bytes, a file
    laid out as format version 1 was (deflated), sparse files past the size cap, a
    folder, a FIFO (which must not block the loader) and a missing file."""
    shipped = sorted(runtime.SHIPPED_WEIGHTS.glob("*.npz"))
    version1 = io.BytesIO()
    with zipfile.ZipFile(version1, "w", zipfile.ZIP_DEFLATED) as archive:
        if shipped:
            with zipfile.ZipFile(shipped[0]) as new:
                for info in new.infolist():
                    archive.writestr(info.filename, new.read(info))
    files = {
        "empty.npz": b"", "one.npz": b"P", "zeros.npz": bytes(21), "text.npz": b"hello\n",
        "random.npz": rng.bytes(1000), "random-large.npz": rng.bytes(100_000),
        "png.npz": b"\x89PNG\r\n\x1a\n" + bytes(100), "fake-zip.npz": b"PK\x03\x04 not a zip",
        "empty-zip.npz": b"PK\x05\x06" + bytes(18), "version1.npz": version1.getvalue(),
    }
    for name, blob in files.items():
        (folder / name).write_bytes(blob)
    for name, size in (("sparse.npz", 2**31), ("just-over.npz", MAX_FILE_BYTES + 1)):
        with open(folder / name, "wb") as handle:
            handle.truncate(size)  # sparse: no disk used
    (folder / "folder.npz").mkdir()
    os.mkfifo(folder / "fifo.npz")
    return [*(folder / name for name in files), folder / "sparse.npz", folder / "just-over.npz",
            folder / "folder.npz", folder / "fifo.npz", folder / "missing.npz"]


@pytest.fixture(scope="module")
def small_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("small")
    return {name: small_weights(folder / f"{name}.npz", name) for name in SMALL_MODELS}


def test_the_small_files_load_run_and_read_back_in_plain_numpy(small_files, tmp_path):
    forge = Forger(tmp_path / "resigned.npz")
    for name, path in small_files.items():
        weights = load_weights(path)
        meta, arrays = stored_content(path)
        assert weights.meta == meta and weights.space == SMALL_MODELS[name][2]
        for key, value in weights.params.items():
            assert value.dtype == np.float32
            np.testing.assert_array_equal(value, arrays[f"param.{key}"])
        predictor = runtime.from_weights(weights)
        width = get_skeleton(weights.skeleton).frame_width
        assert np.all(np.isfinite(predictor.predict(np.zeros((predictor.min_history, width)), 5)))
        # The same content written again gives the same bytes: the layout is canonical.
        assert forge(meta, arrays, sign=False) == path.read_bytes()
        # Re-signed content that is still consistent is a file like any other.
        forge({**meta, "name": "renamed"}, arrays)
        assert load_weights(forge.scratch).name == "renamed"


@pytest.mark.slow
def test_every_altered_or_hostile_file_is_refused_within_the_memory_bound(small_files, tmp_path):
    rng = np.random.default_rng(13)
    forge = Forger(tmp_path / "scratch.npz")
    cases = []
    for category, make in CATEGORIES.items():
        for path in small_files.values():
            meta, arrays = stored_content(path)
            made = make(path.read_bytes(), meta, arrays, forge, rng)
            cases += [(category, problem, blob) for problem, blob in made]
    (tmp_path / "others").mkdir()
    others = not_weights_files(tmp_path / "others", rng)
    cases += [("not weights files: odd bytes, version 1, sparse, folder, FIFO", None, path)
              for path in others]
    counts, failures = Counter(), []
    target = tmp_path / "altered.npz"
    tracemalloc.start()
    try:
        for category, problem, blob in cases:
            if isinstance(blob, bytes):
                target.write_bytes(blob)
                path, size = target, len(blob)
            else:
                path, size = blob, 0  # sparse files, a folder, a FIFO: nothing may be read
            counts[category] += 1
            tracemalloc.reset_peak()
            before = tracemalloc.get_traced_memory()[0]
            try:
                load_weights(path)
            except WeightsError as error:
                peak = tracemalloc.get_traced_memory()[1] - before
                if str(path) not in str(error):
                    failures.append((category, "the message does not name the file", str(error)))
                elif problem is not None and not re.search(problem, error.problem):
                    failures.append((category, f"expected {problem!r}", error.problem))
                elif peak > memory_bound(size):
                    failures.append((category, f"peak {peak:,} bytes", error.problem))
            else:
                failures.append((category, "LOADED", problem))
    finally:
        tracemalloc.stop()
    print("\n".join(f"{count:5d}  {category}" for category, count in counts.items()))
    assert not failures, failures[:10]
    assert sum(counts.values()) >= 1000, counts


def test_loading_the_shipped_files_stays_within_the_memory_bound():
    shipped = sorted(runtime.SHIPPED_WEIGHTS.glob("*.npz"))
    if not shipped:
        pytest.skip("no shipped weights in motion_core/weights yet")
    tracemalloc.start()
    try:
        for path in shipped:
            tracemalloc.reset_peak()
            before = tracemalloc.get_traced_memory()[0]
            weights = load_weights(path)
            peak = tracemalloc.get_traced_memory()[1] - before
            assert peak <= memory_bound(path.stat().st_size), (path.name, peak)
            del weights
    finally:
        tracemalloc.stop()


def test_save_weights_refuses_what_load_weights_would(small_files, tmp_path):
    meta, arrays = stored_content(small_files["dgcn-h36m"])
    params = {k.removeprefix("param."): v for k, v in arrays.items() if k.startswith("param.")}
    arguments = dict(
        name="x", model="dgcn", config=meta["config"], skeleton="h36m", input_frames=4,
        output_frames=3, mean=arrays["stats.mean"], std=arrays["stats.std"],
        used_dims=arrays["stats.used_dims"], params=params, extra={"space": "angle"},
    )
    load_weights(save_weights(tmp_path / "ok.npz", **arguments))
    for change, problem in (
        ({"config": {**meta["config"], "output_frames": 30000}}, "output_frames"),
        ({"params": {**params, "last.bias": params["last.bias"][:-1]}}, "config implies"),
        ({"params": {k: v for k, v in params.items() if k != "last.bias"}}, "lacks"),
        ({"std": np.zeros_like(arrays["stats.std"])}, "zero or negative"),
        ({"model": "transformer"}, "unknown model kind"),
    ):
        with pytest.raises(ValueError, match=problem):
            save_weights(tmp_path / "bad.npz", **{**arguments, **change})
        assert not (tmp_path / "bad.npz").exists()
