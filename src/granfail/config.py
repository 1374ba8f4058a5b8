"""Run configuration: TOML files, named presets and dotted-key overrides, validated up front.

A configuration is a two-level table (``[scene]``, ``[simulation]``, ``[fill]``, ``[relax]``,
``[pull]``, ``[output]``) plus the top-level keys ``seed`` and ``backend``. Every key has a
default (:data:`SCHEMA`); a TOML file, a preset and ``key=value`` overrides only name what they
change. Unknown keys, wrong types and out-of-range values raise :class:`ConfigError` naming the
key, the value and what is allowed, and :func:`check_feasible` rejects configurations that
cannot be built (a column narrower than the intruder, more beads than fit) — all before any
simulation work starts.

Units: lengths of the column in ``D_i`` (``scene.bead_diameter`` in m), forces of the pull
criteria in ``F_0``, durations of the fill and relax phases in s, windows and sampling in time
units ``sqrt(D_i/g)``, the pull rate in N/s.
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

from .errors import ConfigError

#: Random close packing: no random pour packs denser, so it bounds the number of beads that fit.
MAX_PACKING_FRACTION = 0.64
#: Largest neighbour skin (bead diameters): beyond it every body is everybody's neighbour.
MAX_SKIN = 5.0
#: Longest run a configuration may plan (steps to reach pull.max_force): beyond it a run
#: would take years.
MAX_PLANNED_STEPS = 1e11


@dataclass(frozen=True)
class Key:
    """What one configuration key accepts."""

    default: Any
    kind: type | tuple[type, ...]
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[Any, ...] | None = None
    help: str = ""
    nullable: bool = False


_F = (int, float)
SCHEMA: dict[str, dict[str, Key] | Key] = {
    "seed": Key(0, int, low=0, high=2 ** 63 - 1, help="seed of every random choice of the run"),
    "backend": Key("numba", str, help="simulator backend name"),
    "scene": {
        "column_diameter": Key(1.49, _F, low=0, high=20, low_open=True, help="D_c in D_i"),
        "fill_height": Key(4.18, _F, low=0, high=20, low_open=True, help="H in D_i"),
        "bead_diameter": Key(0.005, _F, low=1e-4, high=0.02, help="d in m"),
        "friction": Key("table1", str, choices=("table1", "low"), help="friction set of SPEC section 1"),
        "mu_intruder_bead": Key(None, _F, low=0, high=10, nullable=True, help="override of one friction coefficient"),
        "mu_bead_bead": Key(None, _F, low=0, high=10, nullable=True, help="override of one friction coefficient"),
        "mu_bead_side": Key(None, _F, low=0, high=10, nullable=True, help="override of one friction coefficient"),
        "youngs_scale": Key(1.0, _F, low=1e-6, high=1, help="multiplies every Young's modulus"),
    },
    "simulation": {
        "dt": Key("auto", (str, int, float), help="time step in s, or 'auto' = dt_reference / sqrt(youngs_scale)"),
        "dt_reference": Key(5e-7, _F, low=1e-9, high=1e-3, help="time step at full stiffness (s)"),
        "pull_dt": Key(None, _F, low=1e-9, high=1e-3, nullable=True,
                       help="time step of the pull phase (s; numba): the quasi-static pull needs no step as short "
                            "as the pour's impacts; unset = simulation.dt"),
        "skin": Key("auto", (str, int, float), help="neighbour skin in bead diameters, or 'auto' (the backend's choice; Numba tunes it at run time)"),
        "threads": Key(0, int, low=0, high=1024, help="worker threads (0 = backend default)"),
        "chunk_steps": Key(1000, int, low=1, high=10 ** 6, help="steps per compiled chunk"),
        "stability": Key("error", str, choices=("error", "warn")),
        "max_rayleigh_fraction": Key(0.3, _F, low=0, high=1, low_open=True,
                                     help="largest allowed dt / Rayleigh time step"),
        "tangential_cap": Key("spring", str, choices=("spring", "total"),
                              help="what mu |F_n| caps: the tangential spring (SPEC, LIGGGHTS) or spring plus "
                                   "damping (numba only)"),
        "limit_damping": Key(False, bool, help="never let the damped normal force turn attractive (numba only)"),
    },
    "fill": {
        "mass_flow_rate": Key(0.5, _F, low=1e-3, high=100, help="poured mass per second (kg/s)"),
        "n_beads": Key(0, int, low=0, high=10 ** 7, help="beads to pour; 0 = pour_fraction of the bed volume"),
        "pour_fraction": Key(0.60, _F, low=0, high=MAX_PACKING_FRACTION, low_open=True,
                             help="poured bead volume / (bed volume below H) when n_beads = 0"),
        "insert_gap": Key(0.3, _F, low=0, high=20, help="gap between H and the insertion region (D_i)"),
        "insert_height": Key(1.0, _F, low=0, high=20, low_open=True, help="thickness of the insertion region (D_i)"),
        "insert_speed": Key(0.5, _F, low=0, high=20, help="initial downward speed of poured beads (m/s)"),
        "batch_interval": Key(0.005, _F, low=0, high=1, low_open=True, help="time between insertions (s)"),
        "max_time": Key(20.0, _F, low=0, high=1000, low_open=True, help="give up pouring after this time (s)"),
        "hold_intruder": Key(0.0, _F, low=0, high=100,
                             help="press the intruder onto the floor with this many times its weight during the "
                                  "fill, settle and relax (released when the pull starts; 0 = free)"),
    },
    "relax": {
        "ke_threshold": Key(1e-6, _F, low=0, high=1, low_open=True,
                            help="mean kinetic energy per bead at rest, in m_bead g d"),
        "max_time": Key(3.0, _F, low=0, high=1000, low_open=True, help="longest relaxation of each stage (s)"),
        "rattler_wait": Key(0.05, _F, low=0, high=1000, help="accept a bed at rest but for rattlers after this time (s)"),
        "trim": Key(True, bool, help="remove beads whose centre is above H after settling"),
    },
    "pull": {
        "rate": Key(1.0, _F, low=1e-3, high=1e5, help="r in F = m_i g + r t (N/s)"),
        "first_motion_rise": Key(0.005, _F, low=0, high=1, low_open=True, help="rise at first motion (D_i)"),
        "escape_rise": Key(0.05, _F, low=0, high=5, low_open=True, help="rise needed for escape (D_i)"),
        "escape_velocity": Key(0.05, _F, low=0, high=100, low_open=True,
                               help="upward speed needed for escape (sqrt(g D_i))"),
        "velocity_window": Key(0.05, _F, low=0, high=100, low_open=True,
                               help="window of the intruder's mean velocity (time units)"),
        "out_height": Key(0.5, _F, low=0, high=20, help="the intruder's bottom this far above the bed ends the pull (D_i)"),
        "out_rise": Key(0.0, _F, low=0, high=20, help="or, after escape, a rise this large ends it (D_i; 0 = off)"),
        "max_force": Key(500.0, _F, low=0, high=1e5, low_open=True, help="stop without escape at this F_p (F_0)"),
        "after_escape": Key("hold", str, choices=("hold", "ramp"),
                            help="after escape: hold F_p at its escape value, or keep ramping"),
        "max_hold_time": Key(50.0, _F, low=0, high=1e4, low_open=True,
                             help="give up if the intruder is not out this long after escape (time units)"),
    },
    "output": {
        "sample_interval": Key(0.02, _F, low=1e-4, high=10, help="time between series samples (time units)"),
        "fw_window": Key(0.13, _F, low=0, high=100, low_open=True, help="F_w averaging window (time units)"),
        "average_window": Key(0.13, _F, low=0, high=100, low_open=True, help="running-average window (time units)"),
        "nb_window": Key(0.84, _F, low=0, high=100, low_open=True, help="N_b window (time units)"),
        "snapshot_every_force": Key(1.0, _F, low=0, high=1e4, help="snapshot every dF_p during the pull (F_0; 0 = off)"),
        "snapshot_every_steps": Key(0, int, low=0, high=10 ** 12, help="snapshot every k steps of every phase (0 = off)"),
        "map_forces": Key([], list, help="pull forces (F_0) at which (r, z) force maps are stored"),
        "map_cell": Key(0.1, _F, low=0.01, high=5, help="cell size of the force maps (D_i)"),
        "checkpoint_wall_s": Key(60.0, _F, low=0, high=86400, help="wall time between checkpoints (s)"),
        "compression": Key(4, int, low=0, high=9, help="gzip level of the snapshot datasets"),
    },
}


def _key(path: str) -> Key:
    head, _, tail = path.partition(".")
    node = SCHEMA.get(head)
    if node is None:
        raise ConfigError(f"unknown config key {path!r}; allowed sections and keys: {', '.join(all_keys())}")
    if isinstance(node, Key):
        if tail:
            raise ConfigError(f"unknown config key {path!r}: {head!r} is a value, not a section")
        return node
    if tail not in node:
        raise ConfigError(f"unknown config key {path!r}; allowed keys in [{head}]: {', '.join(node)}")
    return node[tail]


def all_keys() -> list[str]:
    """Every dotted key of the schema."""
    out = []
    for head, node in SCHEMA.items():
        if isinstance(node, Key):
            out.append(head)
        else:
            out.extend(f"{head}.{k}" for k in node)
    return out


def _check(path: str, value: Any) -> Any:
    spec = _key(path)
    if value is None:
        if spec.nullable:
            return None
        raise ConfigError(f"{path} must not be empty")
    kinds = spec.kind if isinstance(spec.kind, tuple) else (spec.kind,)
    # bool is an int in Python; a flag given where a number is wanted is a mistake.
    if isinstance(value, bool) and bool not in kinds:
        raise ConfigError(f"{path} = {value!r} must be {_kind_name(kinds)}, not a boolean")
    if not isinstance(value, kinds):
        raise ConfigError(f"{path} = {value!r} must be {_kind_name(kinds)}")
    if isinstance(value, str) and float in kinds:
        if value != "auto":
            raise ConfigError(f"{path} = {value!r}; allowed: a positive number or 'auto'")
        return value
    if spec.choices is not None and value not in spec.choices:
        raise ConfigError(f"{path} = {value!r}; allowed: {', '.join(map(repr, spec.choices))}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not math.isfinite(value):
            raise ConfigError(f"{path} = {value!r} must be finite")
        low, high = spec.low, spec.high
        if float in kinds and spec.low is None and path in ("simulation.dt", "simulation.skin"):
            low = 0.0
        if path in ("simulation.dt", "simulation.skin") and value <= 0:
            raise ConfigError(f"{path} = {value!r} must be > 0 or 'auto'")
        if path == "simulation.skin" and value > MAX_SKIN:
            raise ConfigError(f"{path} = {value!r} must be <= {MAX_SKIN:g} bead diameters or 'auto'")
        if path == "simulation.dt" and value > 1e-2:
            raise ConfigError(f"{path} = {value!r} must be <= 0.01 s or 'auto'")
        if low is not None and (value < low or (spec.low_open and value == low)):
            raise ConfigError(f"{path} = {value!r} must be {'>' if spec.low_open else '>='} {low:g}")
        if high is not None and value > high:
            raise ConfigError(f"{path} = {value!r} must be <= {high:g}")
    if path == "output.map_forces":
        for k, f in enumerate(value):
            if isinstance(f, bool) or not isinstance(f, (int, float)) or not (math.isfinite(f) and f >= 0):
                raise ConfigError(f"output.map_forces[{k}] = {f!r} must be a finite number >= 0 (F_0)")
    return value


def _kind_name(kinds: Iterable[type]) -> str:
    names = {int: "an integer", float: "a number", str: "a string", bool: "true or false", list: "a list"}
    return " or ".join(dict.fromkeys(names.get(k, k.__name__) for k in kinds))


def describe_keys() -> str:
    """One line per key: dotted name, default, allowed values or range, meaning (``granfail config --keys``)."""
    lines = []
    for path in all_keys():
        spec = _key(path)
        if spec.choices is not None:
            allowed = "one of " + ", ".join(map(repr, spec.choices))
        elif spec.low is not None or spec.high is not None or path in ("simulation.dt", "simulation.skin"):
            low = spec.low if spec.low is not None else 0
            high = spec.high if spec.high is not None else (MAX_SKIN if path == "simulation.skin" else
                                                              0.01 if path == "simulation.dt" else None)
            lo = f"{'(' if spec.low_open or spec.low is None else '['}{low:g}"
            hi = f"{high:g}]" if high is not None else "inf)"
            allowed = f"range {lo}, {hi}" + (" or 'auto'" if isinstance(spec.default, str) else "")
            if spec.nullable:
                allowed += " or unset"
        else:
            allowed = _kind_name(spec.kind if isinstance(spec.kind, tuple) else (spec.kind,))
        lines.append(f"{path} = {spec.default!r}  [{allowed}]  {spec.help}".rstrip())
    return "\n".join(lines)


def defaults() -> dict[str, Any]:
    """The default configuration as a nested dict."""
    out: dict[str, Any] = {}
    for head, node in SCHEMA.items():
        if isinstance(node, Key):
            out[head] = copy.deepcopy(node.default)
        else:
            out[head] = {k: copy.deepcopy(v.default) for k, v in node.items()}
    return out


# Presets name only what they change from the defaults. The costs and deviations they buy are
# measured by benchmarks/tradeoff.py (see BENCHMARKS.md and docs/protocol.md).
# Reference geometry (D_c = 1.49 D_i, H = 4.18 D_i, 5 mm beads) at reduced cost: softened moduli
# with the time step scaled by the Rayleigh criterion, a fast pour and a fast pull. Shared by the
# demo and by every run of the study grid.
_REDUCED_COST: dict[str, Any] = {
    # Moduli / 1000 over-compressed the contacts at the reference column's failure force
    # (overlaps of a quarter radius, a blow-up); / 333 keeps them below about 0.15 r.
    "scene": {"youngs_scale": 3e-3},
    "fill": {"mass_flow_rate": 1.0},
    "relax": {"ke_threshold": 1e-5, "max_time": 1.0, "rattler_wait": 0.02},
    "pull": {"rate": 40.0, "out_rise": 0.5},
}

PRESETS: dict[str, dict[str, Any]] = {
    "demo": {**copy.deepcopy(_REDUCED_COST),
             "output": {"sample_interval": 0.05, "snapshot_every_force": 2.0, "checkpoint_wall_s": 30.0}},
    # Full fidelity: SPEC Table 1, dt = 5e-7 s, r = 1 N/s.
    "reference": {
        "scene": {"youngs_scale": 1.0},
        "simulation": {"dt": 5e-7},
        "pull": {"rate": 1.0},
        "output": {"map_forces": [0.0, 5.0, 10.0, 20.0]},
    },
    # Base of the SPEC section 7 grid (see granfail.study.STUDY_GRID), measured against the
    # full-fidelity runs by benchmarks/fidelity.py (group "study_candidate", the same settings):
    # Table 1 moduli (softened moduli fail another way: early creep), the intruder held on the
    # floor through fill and relaxation, the pour at 1e-6 s (its impacts keep 20 steps per
    # contact) and the pull at 2e-6 s (0.30 of the Rayleigh step; 5e-7 s gave the same escape
    # within the chaos floor), 5 N/s (on the same packings 40 N/s raised the escape force by
    # 9-15 % over 1 N/s, 5 N/s by 1-6 %).
    "study": {"scene": {"youngs_scale": 1.0},
              "simulation": {"dt": 1e-6, "pull_dt": 2e-6},
              "fill": {"mass_flow_rate": 1.0, "hold_intruder": 1.0},
              "relax": {"ke_threshold": 1e-5, "max_time": 1.0, "rattler_wait": 0.02},
              "pull": {"rate": 5.0, "out_rise": 0.5},
              "output": {"snapshot_every_force": 0.0, "checkpoint_wall_s": 60.0}},
}


#: What each preset costs and how far it is from full fidelity on the reference column, as
#: measured by benchmarks/fidelity.py (which writes this file; never edited by hand).
PRESET_FIDELITY_FILE = Path(__file__).with_name("preset_fidelity.json")


def preset_notes(preset: str) -> list[str]:
    """The measured cost and deviation of a preset, as lines of text (empty if never measured)."""
    import json

    if not PRESET_FIDELITY_FILE.exists():
        return []
    notes = json.loads(PRESET_FIDELITY_FILE.read_text()).get(preset)
    return list(notes["lines"]) if notes else []


#: Markers of the block of docs/protocol.md that shows :data:`PRESET_FIDELITY_FILE`.
PRESET_NOTES_BEGIN, PRESET_NOTES_END = "<!-- preset-fidelity -->", "<!-- /preset-fidelity -->"


def preset_notes_markdown() -> str:
    """Every preset's measured notes as Markdown (the block of docs/protocol.md between
    :data:`PRESET_NOTES_BEGIN` and :data:`PRESET_NOTES_END`; benchmarks/fidelity.py writes it)."""
    parts = []
    for name in PRESETS:
        notes = preset_notes(name)
        parts.append(f"**`{name}`**" + (":\n\n" + "\n".join(f"- {line}" for line in notes) if notes
                                        else ": not measured against full fidelity yet"))
    return "\n" + "\n\n".join(parts) + "\n"


def merge(base: Mapping[str, Any], changes: Mapping[str, Any], where: str = "config") -> dict[str, Any]:
    """``base`` updated by the nested ``changes``, every changed key validated."""
    out = copy.deepcopy(dict(base))
    for head, value in changes.items():
        node = SCHEMA.get(head)
        if node is None:
            raise ConfigError(f"{where}: unknown config key {head!r}; allowed: {', '.join(SCHEMA)}")
        if isinstance(node, Key):
            out[head] = _check(head, value)
            continue
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: [{head}] must be a table of keys, got {value!r}")
        for k, v in value.items():
            try:
                out[head][k] = _check(f"{head}.{k}", v)
            except ConfigError as exc:
                raise ConfigError(f"{where}: {exc}") from None
    return out


def parse_override(text: str) -> tuple[str, Any]:
    """``"pull.rate=50"`` -> ``("pull.rate", 50)``; values are read as TOML, else as strings."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(f"override {text!r} must look like section.key=value")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    _key(key)
    return key, value


def nest(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Dotted keys -> nested dict."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        head, _, tail = key.partition(".")
        if tail:
            out.setdefault(head, {})[tail] = value
        else:
            out[head] = value
    return out


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a config TOML file (not yet validated)."""
    from ._toml import read_toml

    return read_toml(path, "config file")


def build(*, path: str | Path | None = None, preset: str | None = None,
          overrides: Mapping[str, Any] | Iterable[str] = ()) -> dict[str, Any]:
    """Defaults, then a preset, then a TOML file, then overrides; validated and feasibility-checked.

    Parameters
    ----------
    path : path, optional
        A config TOML file.
    preset : str, optional
        One of :data:`PRESETS`.
    overrides : mapping of dotted key to value, or iterable of ``"key=value"`` strings
    """
    cfg = defaults()
    if preset is not None:
        if preset not in PRESETS:
            raise ConfigError(f"unknown preset {preset!r}; allowed: {', '.join(PRESETS)}")
        cfg = merge(cfg, PRESETS[preset], f"preset {preset!r}")
    if path is not None:
        data = load_toml(path)
        if not data and preset is None:
            # An empty file would silently mean the full-fidelity defaults (hours of computing).
            raise ConfigError(f"config file {str(path)!r} sets no keys; name a preset (--preset "
                              f"{', '.join(PRESETS)}) or set the keys to change from the defaults")
        cfg = merge(cfg, data, f"config file {str(path)!r}")
    if isinstance(overrides, Mapping):
        flat = dict(overrides)
    else:
        flat = dict(parse_override(o) for o in overrides)
    for key in flat:
        _key(key)
    cfg = merge(cfg, nest(flat), "override")
    check_feasible(cfg)
    return cfg


def validate(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Check a complete nested config (e.g. read back from a run file) and return a copy."""
    out = merge(defaults(), cfg)
    check_feasible(out)
    return out


def check_feasible(cfg: Mapping[str, Any]) -> None:
    """Reject configurations that validate key by key but cannot be run (before any work).

    Raises
    ------
    ConfigError
        Column narrower than the intruder or without room for a bead beside it, a bed lower
        than the intruder, more beads than fit below ``H`` at random close packing, escape
        criteria that contradict each other.
    """
    from . import scenes

    sc = cfg["scene"]
    # pullout_column owns the geometric checks (column vs intruder, height vs intruder).
    _, geom = scenes.pullout_column(column_diameter=sc["column_diameter"], fill_height=sc["fill_height"],
                                    bead_diameter=sc["bead_diameter"] / scenes.INTRUDER_DIAMETER)
    n = cfg["fill"]["n_beads"]
    if n:
        fit = max_beads(geom.column_diameter, geom.fill_height, geom.bead_diameter, geom.intruder_diameter)
        if n > fit:
            raise ConfigError(f"fill.n_beads = {n} beads do not fit below H = {sc['fill_height']:g} D_i in a "
                              f"{sc['column_diameter']:g} D_i column: at most {fit} fit at random close "
                              f"packing ({MAX_PACKING_FRACTION})")
    p = cfg["pull"]
    if p["escape_rise"] < p["first_motion_rise"]:
        raise ConfigError(f"pull.escape_rise = {p['escape_rise']!r} must be >= pull.first_motion_rise = "
                          f"{p['first_motion_rise']!r}: escape cannot come before first motion")


def max_beads(column_diameter: float, height: float, bead_diameter: float, intruder_diameter: float) -> int:
    """Most beads (SI sizes) that fit below ``height`` around the intruder at random close packing."""
    space = math.pi * column_diameter ** 2 / 4.0 * height - math.pi * intruder_diameter ** 3 / 6.0
    return int(MAX_PACKING_FRACTION * space / (math.pi * bead_diameter ** 3 / 6.0))


def get(cfg: Mapping[str, Any], path: str) -> Any:
    """Value of a dotted key."""
    _key(path)
    head, _, tail = path.partition(".")
    return cfg[head][tail] if tail else cfg[head]


def to_toml(cfg: Mapping[str, Any]) -> str:
    """TOML text of a config (keys whose value is None are left out: they mean 'not set')."""
    import tomli_w

    clean = {h: ({k: v for k, v in n.items() if v is not None} if isinstance(n, Mapping) else n)
             for h, n in cfg.items()}
    return tomli_w.dumps(clean)
