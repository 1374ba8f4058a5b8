"""One HDF5 file per run: written as the run goes, read back with :class:`RunFile`.

The layout is documented in ``docs/run-file.md``. In short::

    /                       attrs: format, schema_version, granfail_version, backend, created_utc,
                            config_toml, scene_toml (initial scene), options_json, geometry_json
    /series/raw/<field>     1-D float64, one row per sample (SAMPLE_FIELDS), resizable
    /snapshots/sNNNNNN      one group per snapshot: bodies, contacts, wall contacts, wall forces
    /maps/mNNN              (r, z) force maps at chosen pull forces
    /checkpoint             simulator state + protocol state, replaced at every checkpoint
    /events                 dataset ``json`` (UTF-8 bytes) holding the run's events
    /summary                attr ``json`` holding its summary

Writes happen in :meth:`RunFileWriter.commit`, which opens the file, appends everything pending
since the last commit, replaces the checkpoint and closes the file again. A run killed between
commits leaves a consistent file that lost at most the work since the last commit; rows and
snapshots written after the last checkpoint (possible only if a commit was interrupted) are cut
off by :meth:`RunFileWriter.truncate_to_checkpoint` on resume.
"""

from __future__ import annotations

import datetime as _dt
import json
import re
import time
import tomllib
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import h5py
import numpy as np

from . import checkpoints
from .errors import ConfigError
from .snapshot import ContactSet, Snapshot

FORMAT = "granfail-run"
SCHEMA_VERSION = 2
_JSON_PREFIX = "json:"


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"cannot store {type(obj).__name__} as JSON")


def dumps(obj: Any) -> str:
    """JSON text of plain data (NumPy scalars allowed); NaN is kept as JSON's NaN extension."""
    return json.dumps(obj, default=_json_default, sort_keys=True)


# ------------------------------------------------------------------------------ nested dicts
def _has_array(value: Any) -> bool:
    if isinstance(value, np.ndarray):
        return True
    if isinstance(value, Mapping):
        return any(_has_array(v) for v in value.values())
    return False


def write_tree(group: h5py.Group, data: Mapping[str, Any], compression: int | None = None) -> None:
    """Store a dict: arrays as datasets, dicts holding arrays as subgroups, the rest as JSON attrs.

    JSON keeps Python floats exactly (shortest repr round trip), so a simulator state stored
    this way restores bit for bit; NumPy scalars are stored as their Python value.
    """
    for key, value in data.items():
        key = str(key)
        if isinstance(value, np.ndarray):
            _dataset(group, key, value, compression)
        elif isinstance(value, Mapping) and _has_array(value):
            write_tree(group.create_group(key), value, compression)
        else:
            group.attrs[_JSON_PREFIX + key] = dumps(value)


def read_tree(group: h5py.Group) -> dict[str, Any]:
    """Inverse of :func:`write_tree`."""
    out: dict[str, Any] = {}
    for key, value in group.attrs.items():
        if key.startswith(_JSON_PREFIX):
            out[key[len(_JSON_PREFIX):]] = json.loads(value)
        else:
            out[key] = value.decode() if isinstance(value, bytes) else value
    for key, item in group.items():
        if isinstance(item, h5py.Group):
            out[key] = read_tree(item)
        else:
            v = item[()]
            out[key] = v.astype(str) if item.dtype.kind == "O" else v
    return out


def _dataset(group: h5py.Group, key: str, value: np.ndarray, compression: int | None) -> None:
    if value.dtype.kind in "US":
        group.create_dataset(key, data=np.asarray(value, dtype=h5py.string_dtype()))
    elif compression and value.size > 64:
        group.create_dataset(key, data=value, compression="gzip", compression_opts=compression,
                             shuffle=True, chunks=True)
    else:
        group.create_dataset(key, data=value)


# -------------------------------------------------------------------------------- snapshots
def _write_contacts(group: h5py.Group, c: ContactSet, compression: int) -> None:
    write_tree(group, {"i": c.i, "j": c.j, "normal_force": c.normal_force, "tangential_force": c.tangential_force,
                       "overlap": c.overlap, "sliding": c.sliding}, compression)


def _read_contacts(group: h5py.Group) -> ContactSet:
    return ContactSet(group["i"][()], group["j"][()], group["normal_force"][()], group["tangential_force"][()],
                      group["overlap"][()], group["sliding"][()].astype(bool))


def write_snapshot(group: h5py.Group, snap: Snapshot, compression: int, attrs: Mapping[str, Any]) -> None:
    """Store one snapshot in an (empty) group."""
    write_tree(group, {"positions": snap.positions, "velocities": snap.velocities,
                       "angular_velocities": snap.angular_velocities, "radii": snap.radii, "masses": snap.masses,
                       "kinds": snap.kinds, "wall_forces": snap.wall_forces,
                       "external_forces": snap.external_forces, "gravity": np.asarray(snap.gravity)}, compression)
    _write_contacts(group.create_group("contacts"), snap.contacts, compression)
    _write_contacts(group.create_group("wall_contacts"), snap.wall_contacts, compression)
    group.attrs["time"] = float(snap.time)
    group.attrs["step"] = int(snap.step)
    group.attrs["names_json"] = dumps(dict(snap.names))
    group.attrs["wall_names_json"] = dumps(list(snap.wall_names))
    for k, v in attrs.items():
        group.attrs[k] = v


def read_snapshot(group: h5py.Group) -> Snapshot:
    """Rebuild a :class:`Snapshot` from its group."""
    return Snapshot(time=float(group.attrs["time"]), step=int(group.attrs["step"]),
                    positions=group["positions"][()], velocities=group["velocities"][()],
                    angular_velocities=group["angular_velocities"][()], radii=group["radii"][()],
                    masses=group["masses"][()], kinds=group["kinds"][()].astype(np.int8),
                    names=json.loads(group.attrs["names_json"]),
                    contacts=_read_contacts(group["contacts"]), wall_contacts=_read_contacts(group["wall_contacts"]),
                    wall_names=tuple(json.loads(group.attrs["wall_names_json"])),
                    wall_forces=group["wall_forces"][()], external_forces=group["external_forces"][()],
                    gravity=group["gravity"][()])


# ------------------------------------------------------------------------------ file access
def _open_read(path: Path) -> h5py.File:
    # Readers never take the HDF5 file lock, so that `granfail info` on a running run cannot
    # make the run's next commit fail.
    return h5py.File(path, "r", locking=False)


#: A read that fails while another process writes the file is tried again this often.
READ_ATTEMPTS = 6
READ_WAIT_S = 0.25
#: Attributes every run file has (from its creation on).
REQUIRED_ATTRS = ("format", "backend", "config_toml", "scene_toml", "options_json", "geometry_json")


def read_file(path: Path, fn: Callable[[h5py.File], Any]) -> Any:
    """``fn(file)`` on the run file opened for reading, with every failure made a clear error.

    Readers do not lock (a run being written must not be disturbed), so a read can meet the file
    in the middle of a commit; it is tried again a few times. What still fails is reported as
    :class:`~granfail.runlock.RunFileBusyError` ("being written, try again") when a writer holds
    the file's lock, else as a :class:`ConfigError` naming the missing part or the damage.
    """
    from . import runlock

    last: BaseException | None = None
    for attempt in range(READ_ATTEMPTS):
        try:
            with _open_read(path) as f:
                return fn(f)
        except (ConfigError, IndexError):
            raise
        except (KeyError, OSError, RuntimeError, ValueError, TypeError) as exc:
            last = exc
        writer = _other_writer(path)
        if writer is None and attempt >= 1:
            break
        time.sleep(READ_WAIT_S)
    writer = _other_writer(path)
    if writer is not None:
        raise runlock.RunFileBusyError(f"run file {str(path)!r} is being written by {runlock.describe(writer)} "
                                       f"and could not be read just now ({_reason(last)}); try again") from None
    if isinstance(last, KeyError):
        raise ConfigError(f"{str(path)!r} is not a complete granfail run file: {_reason(last)}") from None
    raise ConfigError(f"run file {str(path)!r} is damaged and cannot be read: {_reason(last)}") from None


def _other_writer(path: Path) -> dict[str, Any] | None:
    """The lock holder of ``path`` when it is another process (this one's own hold is no reason)."""
    import os

    from . import runlock

    holder = runlock.owner(path)
    return None if holder is None or holder.get("pid") == os.getpid() else holder


def _reason(exc: BaseException | None) -> str:
    if isinstance(exc, KeyError):
        text = str(exc.args[0]) if exc.args else ""
        m = re.search(r"object '([^']+)' doesn't exist", text)
        return f"{m.group(1)!r} is missing" if m else (f"{text} is missing" if text else "a part is missing")
    return f"{type(exc).__name__}: {exc}" if exc is not None else "unknown error"


def _open_append(path: Path, attempts: int = 40, wait: float = 0.25) -> h5py.File:
    """Open for writing, retrying for a while if another process holds the file."""
    for k in range(attempts):
        try:
            return h5py.File(path, "a")
        except OSError as exc:
            if "lock" not in str(exc).lower() or k == attempts - 1:
                raise
            time.sleep(wait)
    raise AssertionError("unreachable")


def _write_json_in_place(group: h5py.Group, text: str) -> None:
    """JSON that is replaced at every commit (the events), kept in a resizable byte dataset
    ``json`` overwritten in place: rewriting an attribute leaves its old bytes behind (the run
    file grew by kilobytes per checkpoint that way)."""
    data = np.frombuffer(text.encode(), np.uint8)
    ds = group.get("json")
    if ds is None:
        ds = group.create_dataset("json", shape=(data.size,), maxshape=(None,), dtype=np.uint8, chunks=(4096,))
    else:
        ds.resize((data.size,))
    ds[...] = data
    if "json" in group.attrs:
        del group.attrs["json"]  # the older layout's copy


def _read_json(group: h5py.Group) -> Any:
    ds = group.get("json")
    if isinstance(ds, h5py.Dataset):
        return json.loads(ds[()].tobytes().decode())
    return json.loads(group.attrs["json"])


# ----------------------------------------------------------------------------------- writer
class RunFileWriter:
    """Appends to a run file; every :meth:`commit` opens, writes and closes it.

    Parameters
    ----------
    path : path
    compression : int
        gzip level of the snapshot datasets (0 = none).
    """

    def __init__(self, path: str | Path, compression: int = 4) -> None:
        self.path = Path(path)
        self.compression = int(compression)

    def create(self, *, backend: str, config_toml: str, scene_toml: str, options: Mapping[str, Any],
               geometry: Mapping[str, Any], fields: Iterable[str]) -> None:
        """Start a new run file (an existing file at ``path`` is replaced)."""
        from . import __version__

        self.path.parent.mkdir(parents=True, exist_ok=True)
        # Free-space tracking lets the file reuse the space of replaced checkpoints.
        with h5py.File(self.path, "w", fs_strategy="fsm", fs_persist=True) as f:
            f.attrs.update({"format": FORMAT, "schema_version": SCHEMA_VERSION, "granfail_version": __version__,
                            "backend": backend, "config_toml": config_toml, "scene_toml": scene_toml,
                            "options_json": dumps(dict(options)), "geometry_json": dumps(dict(geometry)),
                            "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")})
            raw = f.create_group("series").create_group("raw")
            for name in fields:
                raw.create_dataset(name, shape=(0,), maxshape=(None,), dtype="f8", chunks=(4096,))
            f.create_group("snapshots")
            f.create_group("maps")
            _write_json_in_place(f.create_group("events"), dumps({}))

    def commit(self, *, rows: list[Mapping[str, float]] = (), snapshots: list[tuple[Snapshot, dict]] = (),
               maps: list[tuple[dict[str, np.ndarray], dict]] = (), events: Mapping[str, Any] | None = None,
               checkpoint: Mapping[str, Any] | None = None, summary: Mapping[str, Any] | None = None,
               keep_as: str | None = None) -> None:
        """Append pending rows, snapshots and maps; replace events, checkpoint and summary if given.

        ``checkpoint`` holds ``sim_state`` (dict of arrays/scalars), ``protocol`` (JSON-able
        dict), ``arrays`` (dict of protocol arrays) and ``scene_toml`` (current scene).
        ``keep_as`` also stores this checkpoint under that name for good (e.g. ``"pull_start"``,
        from which :meth:`granfail.protocol.PulloutRun.fork` starts new pulls).
        """
        with _open_append(self.path) as f:
            raw = f["series/raw"]
            if rows:
                for name in raw:
                    ds = raw[name]
                    n = ds.shape[0]
                    ds.resize((n + len(rows),))
                    ds[n:] = np.array([r[name] for r in rows], dtype=float)
            snaps = f["snapshots"]
            for snap, attrs in snapshots:
                write_snapshot(snaps.create_group(f"s{len(snaps):06d}"), snap, self.compression, attrs)
            mgroup = f["maps"]
            for arrays, attrs in maps:
                g = mgroup.create_group(f"m{len(mgroup):03d}")
                write_tree(g, arrays, self.compression)
                g.attrs.update(attrs)
            if events is not None:
                _write_json_in_place(f["events"], dumps(dict(events)))
            if checkpoint is not None:
                checkpoints.write(f, {"sim_state": checkpoint["sim_state"], "arrays": checkpoint.get("arrays", {}),
                                      "protocol": checkpoint["protocol"], "scene_toml": checkpoint["scene_toml"],
                                      "series_rows": raw[next(iter(raw))].shape[0] if len(raw) else 0,
                                      "n_snapshots": len(snaps), "n_maps": len(mgroup)}, keep_as=keep_as)
            if summary is not None:
                g = f.require_group("summary")
                g.attrs["json"] = dumps(dict(summary))
            f.flush()

    def read_checkpoint(self, name: str = "checkpoint") -> dict[str, Any]:
        """A checkpoint (the last one by default): ``sim_state``, ``protocol``, ``arrays``, ``scene_toml``, counts."""
        ckpt = read_file(self.path, lambda f: checkpoints.read(f, name))
        if ckpt is None:
            what = "checkpoint to resume from" if name == "checkpoint" else f"{name!r} checkpoint"
            raise ConfigError(f"run file {str(self.path)!r} has no {what}")
        return ckpt

    def truncate_to_checkpoint(self, ckpt: Mapping[str, Any]) -> None:
        """Drop rows, snapshots and maps written after the checkpoint ``ckpt``."""
        with _open_append(self.path) as f:
            for ds in f["series/raw"].values():
                if ds.shape[0] > ckpt["series_rows"]:
                    ds.resize((ckpt["series_rows"],))
            for group, count in ((f["snapshots"], ckpt["n_snapshots"]), (f["maps"], ckpt["n_maps"])):
                for name in sorted(group)[count:]:
                    del group[name]
            if "summary" in f:
                del f["summary"]


# ----------------------------------------------------------------------------------- reader
class RunFile:
    """Read a run file.

    >>> rf = RunFile("runs/demo/run.h5")                       # doctest: +SKIP
    >>> rf.summary["F_pf_escape"], rf.series["F_p"][-1]          # doctest: +SKIP
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise ConfigError(f"run file {str(self.path)!r} does not exist")
        if not self.path.is_file():
            raise ConfigError(f"run file {str(self.path)!r} is not a file")
        if not h5py.is_hdf5(self.path):
            from . import runlock

            writer = runlock.owner(self.path)
            if writer is not None:
                raise runlock.RunFileBusyError(f"run file {str(self.path)!r} is being created by "
                                               f"{runlock.describe(writer)}; try again")
            raise ConfigError(f"{str(self.path)!r} is not a readable HDF5 file (not a granfail run file)")
        self.attrs = self._read(lambda f: {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()})
        fmt = self.attrs.get("format")
        if fmt != FORMAT:
            raise ConfigError(f"{str(self.path)!r} is not a granfail run file (format attribute {fmt!r})")
        missing = [k for k in REQUIRED_ATTRS if k not in self.attrs]
        if missing:
            raise ConfigError(f"{str(self.path)!r} is not a complete granfail run file: attribute "
                              f"{missing[0]!r} is missing")

    def _read(self, fn: Callable[[h5py.File], Any]) -> Any:
        return read_file(self.path, fn)

    # metadata
    @property
    def config(self) -> dict[str, Any]:
        """The run configuration (nested dict)."""
        try:
            return tomllib.loads(self.attrs["config_toml"])
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"run file {str(self.path)!r} is damaged: its stored config is not TOML ({exc})") from None

    @property
    def backend(self) -> str:
        return str(self.attrs["backend"])

    @property
    def options(self) -> dict[str, Any]:
        """Simulator options used."""
        return json.loads(self.attrs["options_json"])

    @property
    def geometry(self) -> dict[str, float]:
        return json.loads(self.attrs["geometry_json"])

    def scene(self):
        """The initial scene (intruder on the floor, no beads) as a :class:`Scene`."""
        from .scene import Scene

        return Scene.from_dict(tomllib.loads(self.attrs["scene_toml"]))

    def _json_attr(self, group: str) -> dict[str, Any] | None:
        return self._read(lambda f: _read_json(f[group]) if group in f else None)

    @property
    def events(self) -> dict[str, Any]:
        """Phase ends, packing report, failure detections (what the run has found so far)."""
        return self._json_attr("events") or {}

    @property
    def summary(self) -> dict[str, Any] | None:
        """The summary of a finished run (None while it is unfinished)."""
        return self._json_attr("summary")

    @property
    def finished(self) -> bool:
        return self.summary is not None

    @property
    def has_checkpoint(self) -> bool:
        return self._read(checkpoints.exists)

    def checkpoint_info(self) -> dict[str, Any] | None:
        """Phase, time and step of the last checkpoint (None without one)."""
        ckpt = self._read(checkpoints.read)
        if ckpt is None:
            return None
        p = ckpt["protocol"]
        return {"phase": p["phase"], "time": p["time"], "step": p["step"]}

    # data
    @property
    def series(self) -> dict[str, np.ndarray]:
        """Raw sample columns (SI), see :data:`granfail.measures.SAMPLE_FIELDS`."""
        def columns(f: h5py.File) -> dict[str, np.ndarray]:
            out = {k: v[()] for k, v in f["series/raw"].items()}
            if len({len(v) for v in out.values()}) > 1:
                # met in the middle of a commit (columns grow one after the other): read again
                raise RuntimeError("series columns of unequal length")
            return out

        return self._read(columns)

    def windowed(self) -> dict[str, np.ndarray]:
        """The reported series (SI), with the run's windows (:func:`granfail.measures.windowed_series`)."""
        from .measures import windowed_series
        from .units import time_unit

        out = self.config["output"]
        return windowed_series(self.series, time_unit(self.geometry["intruder_diameter"]),
                               fw_window=out["fw_window"], average_window=out["average_window"])

    def __len__(self) -> int:
        return self._read(lambda f: len(f["snapshots"]))

    def snapshot_info(self) -> list[dict[str, Any]]:
        """Time, step, phase and F_p of every stored snapshot."""
        return self._read(lambda f: [dict(f["snapshots"][k].attrs) | {"name": k} for k in sorted(f["snapshots"])])

    def snapshot(self, k: int) -> Snapshot:
        """The k-th stored snapshot (negative k counts from the end)."""
        def one(f: h5py.File) -> Snapshot:
            names = sorted(f["snapshots"])
            if not names:
                raise IndexError(f"{str(self.path)!r} holds no snapshots")
            try:
                name = names[k]
            except IndexError:
                raise IndexError(f"snapshot {k} out of range; the file holds {len(names)}") from None
            return read_snapshot(f["snapshots"][name])

        return self._read(one)

    def snapshots(self) -> list[Snapshot]:
        """Every stored snapshot, in time order."""
        return self._read(lambda f: [read_snapshot(f["snapshots"][k]) for k in sorted(f["snapshots"])])

    def open_append(self) -> h5py.File:
        """The file opened for writing (a context manager), for tables derived from the run
        (e.g. :func:`granfail.analysis.analyse_run_file`); hold its lock (:mod:`granfail.runlock`)."""
        return _open_append(self.path)

    def maps(self) -> list[dict[str, Any]]:
        """The stored (r, z) force maps, each a dict of arrays plus its attrs (``F_p``...)."""
        return self._read(lambda f: [read_tree(f["maps"][k]) for k in sorted(f["maps"])])
