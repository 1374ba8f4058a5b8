"""Checkpoints inside a run file: two fixed slots overwritten in turn, so the file does not grow.

A checkpoint (the simulator's state, the protocol's state and arrays, the scene's frame, and how
much of the file it covers) is packed into one byte string: an uncompressed NumPy ``.npz``
archive of its arrays plus a JSON document of everything else (JSON keeps float64 values exact,
``.npy`` keeps arrays bit for bit). The byte string is written into one of two chunked uint8
datasets, ``/checkpoint_a`` and ``/checkpoint_b``, over the older checkpoint in place; only then
does the root attribute ``checkpoint_slot`` switch to it. A write interrupted half way leaves the
attribute on the other slot, whose checkpoint is intact, and a run that checkpoints a thousand
times reuses the same chunks instead of leaving a thousand freed groups behind (replacing a group
of datasets each time grew the file by about 10 KB per checkpoint).

Files written before this layout keep their checkpoint as a group ``/checkpoint`` (and
``/pull_start``); :func:`read` still reads them.
"""

from __future__ import annotations

import io
import json
from typing import Any, Mapping

import h5py
import numpy as np

SLOTS = ("checkpoint_a", "checkpoint_b")
SLOT_ATTR = "checkpoint_slot"
#: Chunk of the slot datasets (bytes): large enough that a slot of a 25,000-bead state is a few
#: dozen chunks, small enough that a small run does not carry megabytes of slack.
CHUNK = 1 << 18
_ARRAY = "__array__"


def _dumps(obj: Any) -> str:
    from .runfile import dumps

    return dumps(obj)


def pack(checkpoint: Mapping[str, Any]) -> np.ndarray:
    """The checkpoint (a nested dict of arrays and plain data) as one uint8 array."""
    arrays: dict[str, np.ndarray] = {}

    def walk(node: Any, path: str) -> Any:
        if isinstance(node, np.ndarray):
            if node.dtype.kind == "O":
                raise TypeError(f"checkpoint value {path!r} is an object array; store plain arrays")
            key = f"a{len(arrays)}"
            arrays[key] = node
            return {_ARRAY: key}
        if isinstance(node, Mapping):
            return {str(k): walk(v, f"{path}/{k}") for k, v in node.items()}
        return node

    doc = walk(dict(checkpoint), "")
    buf = io.BytesIO()
    np.savez(buf, __doc__=np.frombuffer(_dumps(doc).encode(), np.uint8), **arrays)
    return np.frombuffer(buf.getvalue(), np.uint8)


def unpack(blob: np.ndarray) -> dict[str, Any]:
    """Inverse of :func:`pack`."""
    with np.load(io.BytesIO(np.asarray(blob, np.uint8).tobytes()), allow_pickle=False) as z:
        doc = json.loads(z["__doc__"].tobytes().decode())
        arrays = {k: z[k] for k in z.files if k != "__doc__"}

    def walk(node: Any) -> Any:
        if isinstance(node, dict):
            if set(node) == {_ARRAY}:
                return arrays[node[_ARRAY]]
            return {k: walk(v) for k, v in node.items()}
        return node

    return walk(doc)


def current_slot(f: h5py.File) -> str | None:
    raw = f.attrs.get(SLOT_ATTR)
    if raw is None:
        return None
    name = raw.decode() if isinstance(raw, bytes) else str(raw)
    return name if name in f else None


def write(f: h5py.File, checkpoint: Mapping[str, Any], keep_as: str | None = None) -> None:
    """Write ``checkpoint`` into the slot not in use, then make it the current one."""
    blob = pack(checkpoint)
    now = current_slot(f)
    slot = SLOTS[1] if now == SLOTS[0] else SLOTS[0]
    if slot in f and isinstance(f[slot], h5py.Dataset):
        ds = f[slot]
        ds.resize((blob.size,))
    else:
        if slot in f:
            del f[slot]
        ds = f.create_dataset(slot, shape=(blob.size,), maxshape=(None,), dtype=np.uint8,
                              chunks=(min(CHUNK, max(blob.size, 1)),))
    ds[...] = blob
    f.flush()
    # A fixed-size attribute is rewritten in place; both names have the same length.
    value = np.bytes_(slot)
    if SLOT_ATTR in f.attrs:
        f.attrs.modify(SLOT_ATTR, value)
    else:
        f.attrs[SLOT_ATTR] = value
    if "checkpoint" in f:
        del f["checkpoint"]  # a checkpoint of the older layout, now superseded
    if keep_as is not None and keep_as not in f:
        f.create_dataset(keep_as, data=blob)


def exists(f: h5py.File, name: str = "checkpoint") -> bool:
    if name == "checkpoint":
        return current_slot(f) is not None or isinstance(f.get("checkpoint"), h5py.Group)
    return name in f


def read(f: h5py.File, name: str = "checkpoint") -> dict[str, Any] | None:
    """The checkpoint ``name`` (``"checkpoint"``: the last one), or None when there is none."""
    if name == "checkpoint":
        slot = current_slot(f)
        if slot is not None:
            return unpack(f[slot][()])
    node = f.get(name)
    if node is None:
        return None
    if isinstance(node, h5py.Dataset):
        return unpack(node[()])
    return _read_group(node)


def _read_group(g: h5py.Group) -> dict[str, Any]:
    """A checkpoint of the older layout (a group of datasets and attributes)."""
    from .runfile import read_tree

    return {"sim_state": read_tree(g["sim_state"]), "arrays": read_tree(g["arrays"]),
            "protocol": json.loads(g.attrs["protocol_json"]), "scene_toml": str(g.attrs["scene_toml"]),
            "series_rows": int(g.attrs["series_rows"]), "n_snapshots": int(g.attrs["n_snapshots"]),
            "n_maps": int(g.attrs["n_maps"])}
