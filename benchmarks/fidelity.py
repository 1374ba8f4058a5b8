"""Full fidelity on the reference column, and what every cheaper setting costs against it.

The case that matters is the study's reference column (``D_c = 1.49 D_i``, ``H = 4.18 D_i``, 5 mm
beads, Table 1). Its full-fidelity run is Table 1 moduli, ``dt = 5e-7 s``, pulled at 1 N/s. Every
variant here is measured on that column and compared with that run:

- **packings** (``pack_*``): a full run (fill, settle, trim, relax, pull at 40 N/s) per
  preparation, Young's-modulus scale, fill time step and seed; the pull at 40 N/s is cheap and its
  packing (the ``pull_start`` checkpoint) is the source of the forks below;
- **forks** (``<packing>__r<rate>_dt<dt>``): the same packing pulled again at another rate and/or
  time step (``granfail fork``), so the pull's effect is seen without the preparation's;
- the preparation's effect is read across packings (same pull, other fills or seeds).

Each run is a resumable granfail run in ``--runs`` (outside the repository by default: the run
files are large and a long study outlives a session). The script starts what is missing,
resumes what was interrupted, skips what is finished, and runs ``--jobs`` runs at once, each in
its own ``granfail`` process (one thread each; log in ``<runs>/<name>.log``). Whatever has
finished is measured and written to ``benchmarks/results/fidelity.json`` (one record per run),
``fidelity.md`` (the table) and ``fidelity.png`` (deviation against cost), every time a run ends.

Finished packings (full runs) are also kept small in ``benchmarks/data/fidelity/`` (``--export``):
on a machine without the run folder they are copied in, so the slow pulls fork from them
without paying for the fill again.

Usage::

    python benchmarks/fidelity.py --list                      # the plan and what is done
    python benchmarks/fidelity.py --jobs 2                    # run (or resume) everything missing
    python benchmarks/fidelity.py --only 'pack_hold_Y1_*'     # a subset (fnmatch patterns)
    python benchmarks/fidelity.py --report                    # re-measure finished runs only
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_model  # noqa: E402

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
DEFAULT_RUNS = Path(os.environ.get("GRANFAIL_FIDELITY_RUNS", HERE.parent.parent / "fidelity-runs"))

#: The full-fidelity settings of SPEC section 1/3 (with the preparation of ``REFERENCE_PREP``).
FULL_DT, FULL_RATE = 5e-7, 1.0
#: Larger pull steps shown, at a faster pull, to give the 5e-7 s result (the issue allows the
#: 1 N/s reference at such a step, said in the record): a full-fidelity packing (poured at 5e-7 s)
#: pulled at 1 N/s with one of these steps is a full-fidelity record, with this as its basis.
VALIDATED_PULL_DTS = {
    2e-6: ("pulled at 2e-6 s, not 5e-7 s: on the same two packings at 40 N/s a 2e-6 s pull escaped "
           "-3.1 % / +0.8 % from the 5e-7 s pull, first motion -1.6 % / -6.7 %, against -1.6 % / +1.9 % "
           "and +0.6 % / +6.2 % for a step 1e-4 longer (the chaos floor; group 'dt' and 'chaos')"),
}

#: Preparations (fill and relaxation) as config overrides of the reference preset.
#: The demo's pour and rest criterion at full stiffness; the intruder is free.
_FREE = {"fill.mass_flow_rate": 1.0, "relax.ke_threshold": 1e-5, "relax.max_time": 1.0, "relax.rattler_wait": 0.02}
#: The same, the intruder held on the floor (one extra weight) until the pull: the study's fill.
_HOLD = {**_FREE, "fill.hold_intruder": 1.0}
PREPS: dict[str, dict[str, Any]] = {
    "free": _FREE,
    "hold": _HOLD,
    # The reference preset's own slower pour and stricter rest (0.5 kg/s, 1e-6 m_b g d, 3 s).
    "slowfill": {},
    # "hold" without the trim: pour the number of beads that settles to about H (2,465-2,480 in
    # the held full-stiffness packings), so no overburden is taken away at once.
    "holdnotrim": {**_HOLD, "relax.trim": False, "fill.n_beads": 2475},
    # The study's fill with one thing changed at a time (issue 10, item 3), against "hold" at the
    # same settings (group study_candidate): half the mass flow; a stricter and longer rest (the
    # reference preset's: 1e-6 m_b g d, up to 3 s, rattlers waited for 0.05 s); beads inserted
    # from higher up and faster (gap 1 D_i above H instead of 0.3, 1 m/s instead of 0.5).
    "holdslow": {**_HOLD, "fill.mass_flow_rate": 0.5},
    "holdstrict": {**_HOLD, "relax.ke_threshold": 1e-6, "relax.max_time": 3.0, "relax.rattler_wait": 0.05},
    "holdhigh": {**_HOLD, "fill.insert_gap": 1.0, "fill.insert_speed": 1.0},
}
FILL_CANDIDATES = ("holdslow", "holdstrict", "holdhigh")
REFERENCE_PREP = "hold"
#: Every packing run pulls at this rate (cheap); slower pulls are forks of its packing.
PACK_RATE = 40.0
#: After escape (F_pf is measured) the intruder is followed 0.1 D_i further only: the way out
#: costs as many steps as a fast pull and measures nothing here.
OUT_RISE = 0.1
COMMON = {"pull.out_rise": OUT_RISE, "simulation.threads": 1, "output.snapshot_every_force": 1.0,
          "output.map_forces": [0.0, 10.0, 20.0, 30.0], "output.checkpoint_wall_s": 60.0}
#: beta_0 total persistence is compared at this pull force (F_0), below every failure force seen.
TP_AT_FORCE = 10.0


@dataclass(frozen=True)
class Variant:
    """One run of the study: a packing (full run) or a fork of one."""

    name: str
    group: str
    prep: str
    youngs_scale: float
    seed: int
    dt: float
    pull_rate: float
    source: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    #: Pull on this backend (forks; the packing is always Numba's) and with zeroed history.
    backend: str = "numba"
    zero_history: bool = False
    #: The time step of the fill and relaxation (of the source packing, for a fork).
    pour_dt: float | None = None
    #: The preset a packing run starts from (``overrides`` on top).
    preset: str = "reference"

    @property
    def full_fidelity(self) -> bool:
        """Table 1 moduli, the reference fill poured at 5e-7 s, pulled at 1 N/s at 5e-7 s or at a
        step of :data:`VALIDATED_PULL_DTS`."""
        return (self.youngs_scale == 1.0 and self.pull_rate == FULL_RATE and self.prep == REFERENCE_PREP
                and self.pour_dt == FULL_DT and (self.dt == FULL_DT or self.dt in VALIDATED_PULL_DTS))

    @property
    def full_fidelity_basis(self) -> str | None:
        if not self.full_fidelity:
            return None
        return "Table 1, 5e-7 s, 1 N/s" if self.dt == FULL_DT else VALIDATED_PULL_DTS[self.dt]


def _fmt(x: float) -> str:
    return f"{x:g}".replace("e-0", "e-").replace("+", "")


def pack(prep: str, youngs: float, seed: int, dt: float | None = None, group: str = "packing",
         pull_dt: float | None = None, backend: str = "numba", rate: float = PACK_RATE) -> Variant:
    """A full run (its time step: ``dt`` or the Rayleigh-scaled default; the pull's: ``pull_dt``,
    default the same) on ``backend`` (name suffix ``_lig`` for LIGGGHTS), pulled at ``rate``
    (default :data:`PACK_RATE`; another rate is in the name)."""
    dt = dt if dt is not None else FULL_DT / math.sqrt(youngs)
    name = (f"pack_{prep}_Y{_fmt(youngs)}_dt{_fmt(dt)}" + (f"_pdt{_fmt(pull_dt)}" if pull_dt else "")
            + (f"_r{_fmt(rate)}" if rate != PACK_RATE else "") + f"_s{seed}" + ("_lig" if backend == "liggghts" else ""))
    over = {**PREPS[prep], **COMMON, "scene.youngs_scale": youngs, "simulation.dt": dt, "pull.rate": rate,
            "seed": seed}
    if pull_dt:
        over["simulation.pull_dt"] = pull_dt
    return Variant(name, group, prep, youngs, seed, pull_dt or dt, rate, None, over, backend=backend, pour_dt=dt)


def study_preset_run(seed: int) -> Variant:
    """``granfail run --preset study`` itself (output settings of :data:`COMMON` aside, which
    change no result), named as the reference-preset run of the same settings it equals (a
    test keeps the two equal)."""
    from granfail import config

    cfg = config.build(preset="study")
    same = pack(REFERENCE_PREP, cfg["scene"]["youngs_scale"], seed, dt=cfg["simulation"]["dt"],
                pull_dt=cfg["simulation"]["pull_dt"], group="study_preset", rate=cfg["pull"]["rate"])
    return replace(same, overrides={**COMMON, "seed": seed}, preset="study")


#: Contact-law options a fork can switch on (issue 13), by the tag its name gets.
LAWS: dict[str, dict[str, Any]] = {"capT_limD": {"simulation.tangential_cap": "total", "simulation.limit_damping": True}}


def fork(source: Variant, rate: float, dt: float | None = None, group: str = "fork", law: str | None = None) -> Variant:
    """``source``'s packing pulled at ``rate`` with time step ``dt`` (default: the source's).

    A larger step than the packing's gets ``simulation.stability = "warn"``: the stability check
    sizes the step for the pour's impacts (2.4 m/s), which a pull does not have; the pull's own
    integration error is what the ``dt`` group measures. ``law`` names contact-law options of
    :data:`LAWS` the pull obeys (the packing was made with the SPEC law).
    """
    dt = source.dt if dt is None else dt
    name = f"{source.name}__r{_fmt(rate)}_dt{_fmt(dt)}" + (f"_{law}" if law else "")
    over: dict[str, Any] = {"pull.rate": rate, "pull.out_rise": OUT_RISE, **(LAWS[law] if law else {})}
    if dt != source.dt:
        over["simulation.dt"] = dt
        if dt > source.dt:
            over["simulation.stability"] = "warn"
    return Variant(name, group, source.prep, source.youngs_scale, source.seed, dt, rate, source.name, over,
                   pour_dt=source.pour_dt)


def plan() -> list[Variant]:
    """Every run of the study, in the order they are worth running."""
    ref = {s: pack(REFERENCE_PREP, 1.0, s) for s in range(5)}
    # Cheaper whole runs: full stiffness at dt 1e-6 (the largest step whose pour impacts keep 20
    # steps per contact), and softened moduli with the step scaled by the Rayleigh criterion.
    quick = {s: pack(REFERENCE_PREP, 1.0, s, dt=1e-6, group="prep_dt") for s in range(5)}
    y10 = {s: pack(REFERENCE_PREP, 0.1, s, dt=3e-6, group="youngs") for s in range(2)}
    y100 = {s: pack(REFERENCE_PREP, 0.01, s, dt=7.5e-6, group="youngs") for s in range(2)}
    demo_now = {s: pack("free", 3e-3, s, group="demo_preset") for s in range(2)}
    out: list[Variant] = []
    # 1. The pull's time step at full stiffness: same packing, 40 N/s, 1e-6 and 2e-6 s.
    for s in (0, 1):
        out += [ref[s], fork(ref[s], PACK_RATE, 1e-6, "dt"), fork(ref[s], PACK_RATE, 2e-6, "dt")]
    # 2. The rate alone (10 N/s).
    out += [fork(ref[0], 10.0, 2e-6, "rate"), fork(ref[1], 10.0, 2e-6, "rate")]
    # 2b. The floor of chaos: the same pull with a step 1e-4 longer (no integration error worth
    #     the name, but a trajectory that diverges as any perturbation would). A time-step
    #     deviation within this spread is not the time step's doing.
    out += [fork(ref[0], PACK_RATE, FULL_DT * (1 + 1e-4), "chaos"), fork(ref[1], PACK_RATE, FULL_DT * (1 + 1e-4), "chaos")]
    # 3. The presets as they are (moduli / 333), softened moduli, full stiffness at dt 1e-6 for
    #    the whole run: each a new packing.
    out += [demo_now[0], demo_now[1], y10[0], quick[0], fork(quick[0], 10.0, None, "prep_dt")]
    # 4. The time step at 10 N/s, then the reference pull (1 N/s; at 2e-6 s until the 5e-7 s
    #    pulls have finished: about 1e7 steps each).
    out += [fork(ref[0], 10.0, None, "dt"), fork(y10[0], 10.0, None, "youngs"),
            fork(demo_now[0], 10.0, None, "demo_preset"), fork(ref[0], 1.0, 2e-6, "reference")]
    # 4b. The contact-law options (issue 13) on the same two packings, against the same pull
    #     with the SPEC law (group "dt" above): does the model artefact matter for F_pf?
    out += [fork(ref[s], PACK_RATE, 2e-6, "contact_law", law="capT_limD") for s in (0, 1)]
    # 4c. The study-preset candidate: full stiffness, the pour at 1e-6 s, the pull at 2e-6 s
    #     (simulation.pull_dt), 40 N/s: about 0.95e6 steps, 11 min on one quiet core.
    #     Fills 0-3 ran as the reference preset with these overrides, fill 4 as `granfail run
    #     --preset study` when the preset pulled at 40 N/s (the same physics, tested).
    out += [pack(REFERENCE_PREP, 1.0, s, dt=1e-6, pull_dt=2e-6, group="study_candidate") for s in range(5)]
    # 4c'. The study preset as it is (5 N/s: the rate rows showed 40 N/s 9-15 % high at escape).
    out += [study_preset_run(s) for s in (4, 0, 1, 2, 3)]  # fill 4 first: its pour is the 40 N/s fill 4's (same machine)
    # 4d. The rate alone at 5 N/s on the reference packings (with 1, 10, 40 N/s: the rate curve).
    out += [fork(ref[s], 5.0, 2e-6, "rate") for s in (0, 1)]
    # 4e. The preparation at the study's settings: the trim against pouring the beads that settle
    #     to H (five fills each), then more fills of the study candidate for its mean.
    out += [pack("holdnotrim", 1.0, s, dt=1e-6, pull_dt=2e-6, group="prep_trim") for s in range(5)]
    # 4f. The fill's other knobs, one at a time, at the same settings (two fills each, round robin).
    out += [pack(prep, 1.0, s, dt=1e-6, pull_dt=2e-6, group="prep_fill") for s in (0, 1) for prep in FILL_CANDIDATES]
    #     The slower pour moved escape by +29 % in two fills (1.6 sd): two more.
    out += [pack("holdslow", 1.0, s, dt=1e-6, pull_dt=2e-6, group="prep_fill") for s in (2, 3)]
    out += [pack(REFERENCE_PREP, 1.0, s, dt=1e-6, pull_dt=2e-6, group="study_candidate") for s in range(5, 10)]
    # 5. Candidates for the presets, the seed spread, the rate and the preparation alone.
    out += [y10[1], fork(ref[1], 1.0, 2e-6, "reference"), fork(ref[1], 10.0, None, "dt")]
    for s in (0, 1):
        out += [fork(ref[s], 5.0, 2e-6, "rate"), pack("free", 1.0, s, group="prep")]
    for s in range(1, 5):
        out += [quick[s], fork(quick[s], 10.0, None, "prep_dt")]
    for s in (0, 1):
        out += [y100[s], fork(y100[s], 10.0, None, "youngs"), fork(y10[s], 1.0, None, "youngs")]
    for s in (2, 3, 4):
        out += [ref[s], fork(ref[s], 10.0, 2e-6, "seeds"), fork(ref[s], 1.0, 2e-6, "seeds")]
    out += [pack("slowfill", 1.0, s, group="prep") for s in (0, 1)]
    # 6. Closer to full fidelity: 1 N/s at 1e-6 s, then the full-fidelity pull itself (about
    #    4e7 steps each; resumable across sessions).
    out += [fork(ref[0], 1.0, 1e-6, "reference")]
    out += [fork(ref[s], FULL_RATE, FULL_DT, "full_fidelity") for s in (0, 1)]
    seen: dict[str, Variant] = {}
    for v in out:
        seen.setdefault(v.name, v)
    return list(seen.values())


# ------------------------------------------------------------------------------ running
#: Finished packings kept in the repository, small: their run file without the snapshots (but
#: the one the force-network measure uses) and without the last checkpoint; the pull_start
#: checkpoint is kept, so a fresh machine forks the slow pulls without paying for the fill.
PACKINGS = HERE / "data" / "fidelity"


def _run_file(runs: Path, v: Variant | str) -> Path:
    """The run file of a variant (or of the variant of that name)."""
    return runs / (v if isinstance(v, str) else v.name) / "run.h5"


def export_packing(run_file: Path, out: Path) -> Path:
    """A finished packing's run file, small enough to commit (see :data:`PACKINGS`)."""
    import h5py

    from granfail.runfile import RunFile

    rf = RunFile(run_file)
    f0 = rf.summary["F0_N"]
    info = [(i["name"], i) for i in rf.snapshot_info()]
    keep = {n for n, i in info if i.get("phase") == "relaxed"}
    pulls = [(n, i) for n, i in info if i.get("phase") == "pull"]
    if pulls:
        keep.add(min(pulls, key=lambda ni: abs(ni[1]["F_p"] / f0 - TP_AT_FORCE))[0])
    out.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(run_file, "r", locking=False) as src, h5py.File(out, "w") as dst:
        for k, v in src.attrs.items():
            if k != "checkpoint_slot":
                dst.attrs[k] = v
        for name in ("series", "events", "summary", "pull_start", "maps"):
            if name in src:
                src.copy(src[name], dst, name)
        snaps = dst.create_group("snapshots")
        for n in sorted(keep):
            src.copy(src["snapshots"][n], snaps, n)
    return out


def import_packings(runs: Path, variants: list[Variant]) -> list[str]:
    """Copy the committed packings into ``runs`` where their runs are missing."""
    import shutil

    done = []
    for v in variants:
        src = PACKINGS / f"{v.name}.h5"
        if v.source is None and src.exists() and not _run_file(runs, v).exists():
            _run_file(runs, v).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(src, _run_file(runs, v))
            _imported_marker(runs, v).write_text(f"copied from {src}; measured where it ran\n")
            done.append(v.name)
    return done


def _imported_marker(runs: Path, v: Variant) -> Path:
    """Marks a run copied in from :data:`PACKINGS`: its record (cpu, wall time) is the one of the
    machine it ran on, kept from ``fidelity.json``, not measured again here."""
    return _run_file(runs, v).parent / "IMPORTED"


def _state(runs: Path, v: Variant | str) -> str:
    """'done', 'partial' (resumable), 'pulling' (has its packing, unfinished) or 'missing'."""
    from granfail.runfile import RunFile

    path = _run_file(runs, v)
    if not path.exists():
        return "missing"
    try:
        rf = RunFile(path)
        if rf.finished:
            return "done"
        return "pulling" if "pull_start" in rf.events else "partial"
    except Exception:  # a file being written, or broken: resume decides
        return "partial"


def _command(runs: Path, v: Variant, state: str) -> list[str]:
    exe = [sys.executable, "-m", "granfail.cli"]
    if state in ("partial", "pulling"):
        return exe + ["resume", str(_run_file(runs, v))]
    sets = [f"{k}={json.dumps(val) if isinstance(val, (list, str, bool)) else repr(val)}" for k, val in v.overrides.items()]
    flags = [x for s in sets for x in ("--set", s)]
    if v.source is None:
        engine = ["--backend", v.backend] if v.backend != "numba" else []
        return exe + ["run", "--preset", v.preset, *flags, *engine, "--out", str(runs / v.name), "--force"]
    # always named: a fork runs on its source's backend unless told (a LIGGGHTS packing on Numba)
    engine = ["--backend", v.backend] + (["--zero-history"] if v.zero_history else [])
    return exe + ["fork", str(runs / v.source / "run.h5"), *flags, *engine, "--out", str(runs / v.name), "--force"]


def _ready(runs: Path, v: Variant) -> bool:
    """A fork can start once its source has its packing (the pull_start checkpoint)."""
    return v.source is None or _state(runs, v.source) in ("done", "pulling")


def execute(variants: list[Variant], runs: Path, jobs: int, on_done) -> None:
    """Run every variant not done, ``jobs`` at a time, forks after their source's packing."""
    runs.mkdir(parents=True, exist_ok=True)
    todo = [v for v in variants if _state(runs, v) != "done"]
    active: dict[str, tuple[subprocess.Popen, Variant]] = {}
    env = {**os.environ, "GRANFAIL_PROGRESS_INTERVAL": os.environ.get("GRANFAIL_PROGRESS_INTERVAL", "60")}
    while todo or active:
        for name, (proc, v) in list(active.items()):
            if proc.poll() is not None:
                del active[name]
                print(f"fidelity: {name} ended with exit status {proc.returncode}", flush=True)
                if proc.returncode == 0:
                    on_done()
        while len(active) < jobs:
            nxt = next((v for v in todo if _ready(runs, v)), None)
            if nxt is None:
                break
            todo.remove(nxt)
            state = _state(runs, nxt)
            if state == "done":  # finished meanwhile (by another process): never start it again
                continue
            cmd = _command(runs, nxt, state)
            log = open(runs / f"{nxt.name}.log", "a")
            print(f"fidelity: start {nxt.name}: {' '.join(cmd[3:])}", flush=True)
            active[nxt.name] = (subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env), nxt)
        if not active and todo:
            missing = sorted({v.source for v in todo if v.source})
            print(f"fidelity: nothing can start; waiting for packings of {missing} that are not in this plan "
                  "selection", flush=True)
            return
        time.sleep(5.0)


# ---------------------------------------------------------------------------- measuring
def _interp(x: np.ndarray, y: np.ndarray, at: float) -> float:
    ok = np.isfinite(x) & np.isfinite(y)
    if not ok.any() or at > x[ok].max():
        return math.nan
    return float(np.interp(at, x[ok], y[ok]))


def measure(runs: Path, v: Variant) -> dict[str, Any]:
    """The record of one finished run (forces in F_0 of its own packing, lengths in D_i)."""
    from granfail import ph
    from granfail.network import ContactNetwork
    from granfail.protocol import PHASES
    from granfail.runfile import RunFile

    rf = RunFile(_run_file(runs, v))
    s, ev = rf.summary, rf.events
    f0, di = s["F0_N"], rf.geometry["intruder_diameter"]
    raw = rf.series
    pull = raw["phase"] == PHASES.index("pull")
    fp, rise = raw["F_p"][pull], (raw["z_intruder"][pull] - ev["pull_start"]["z0"]) / di
    t = raw["time"][pull]
    esc_n = s["F_pf_escape_N"]
    rec: dict[str, Any] = {
        "variant": v.name, "group": v.group, "prep": v.prep, "youngs_scale": v.youngs_scale, "dt": v.dt,
        "pull_rate": v.pull_rate, "seed": v.seed, "fork_of": v.source, "full_fidelity": v.full_fidelity,
        "full_fidelity_basis": v.full_fidelity_basis, "pour_dt": v.pour_dt,
        "run_dt": rf.config["simulation"]["dt"], "pull_dt": s.get("pull_dt", s.get("dt")),
        "F_pf_first_motion": s["F_pf_first_motion"], "F_pf_escape": s["F_pf_escape"],
        "F_pf_first_motion_N": s["F_pf_first_motion_N"], "F_pf_escape_N": esc_n, "F0_N": f0,
        "status": s["status"], "packing_fraction": s["packing_fraction"], "n_beads": s["n_beads"],
        "stress_state_N": s["stress_state_N"],
        # (the first runs of the options kept them under [scene]; they are [simulation] keys now)
        "tangential_cap": rf.config["simulation"].get("tangential_cap", rf.config["scene"].get("tangential_cap", "spring")),
        "limit_damping": bool(rf.config["simulation"].get("limit_damping", rf.config["scene"].get("limit_damping", False))),
    }
    if esc_n:
        # Creep before failure: the rise (D_i) at half and at 0.9 of the escape force.
        rec["rise_at_0.5_escape"] = _interp(fp, rise, 0.5 * esc_n)
        rec["rise_at_0.9_escape"] = _interp(fp, rise, 0.9 * esc_n)
        nb = raw["N_b"][pull][fp <= 0.9 * esc_n]
        rec["N_b_before_failure"] = float(np.nanmax(nb)) if np.isfinite(nb).any() else math.nan
        w = rf.windowed()
        rec["F_w_at_escape"] = _interp(w["time"], w["F_w"], ev["escape"]["time"]) / f0
    rec |= _at_rest(rf)
    # One force-network measure: beta_0 total persistence at a fixed pull force.
    info = [(k, i) for k, i in enumerate(rf.snapshot_info()) if i.get("phase") == "pull"]
    if info:
        k, i = min(info, key=lambda ki: abs(ki[1]["F_p"] / f0 - TP_AT_FORCE))
        if abs(i["F_p"] / f0 - TP_AT_FORCE) < 1.0:
            net = ContactNetwork.from_snapshot(rf.snapshot(k))
            rec["TP0_at_F"] = ph.diagrams(net, maxdim=0)[0].total_persistence()
            rec["TP0_force_F0"] = i["F_p"] / f0
    # Cost: a fork pays for its pull only; a packing for fill, relaxation and its 40 N/s pull.
    pull_steps = s["steps"] - ev["pull_start"].get("steps_before", ev["pull_start"]["step"])
    rec |= {"steps": int(pull_steps if v.source else s["steps"]), "pull_steps": int(pull_steps),
            "wall_s": float(s["wall_s"]), "cpu": cpu_model(), "threads": 1, "backend": s["backend"]}
    if rec["steps"] > 0 and s["simulated_time_s"] > 0:
        rec["steps_per_s"] = rec["steps"] / rec["wall_s"]
    return rec


def _at_rest(rf) -> dict[str, float]:
    """The packing at rest (its last relaxed snapshot): contacts per body, bead-bead and
    bead-intruder (walls apart), and wall contacts per body."""
    rest = [k for k, i in enumerate(rf.snapshot_info()) if i.get("phase") == "relaxed"]
    if not rest:
        return {}
    snap = rf.snapshot(rest[-1])
    return {"coordination_number": 2.0 * len(snap.contacts) / snap.n_bodies,
            "wall_contacts_per_body": len(snap.wall_contacts) / snap.n_bodies}


def measured_elsewhere(runs: Path, v: Variant) -> dict[str, Any] | None:
    """The ``fidelity.json`` record of a run copied in from :data:`PACKINGS` (measured on the
    machine it ran on; what the run file alone decides is added if missing), or ``None``."""
    from granfail.runfile import RunFile

    path = RESULTS / "fidelity.json"
    if not (_imported_marker(runs, v).exists() and path.exists()):
        return None
    rec = next((r for r in json.loads(path.read_text()) if r["variant"] == v.name), None)
    return None if rec is None else {**_at_rest(RunFile(_run_file(runs, v))), **rec}


def report(variants: list[Variant], runs: Path, out: Path = RESULTS) -> list[dict[str, Any]]:
    """Measure the finished runs, add deviations from the full-fidelity reference, write files."""
    from granfail.runfile import RunFile

    old = {}
    path = out / "fidelity.json"
    if path.exists():
        old = {r["variant"]: r for r in json.loads(path.read_text())}
    records = []
    for v in variants:
        if v.name in old and _imported_marker(runs, v).exists():
            records.append({**_at_rest(RunFile(_run_file(runs, v))), **old[v.name]})
        elif _state(runs, v) == "done":
            try:
                records.append(measure(runs, v))
            except Exception as exc:  # report what can be measured; name what cannot
                print(f"fidelity: cannot measure {v.name}: {type(exc).__name__}: {exc}", flush=True)
        elif v.name in old:
            records.append(old[v.name])  # measured earlier (its run files may be elsewhere now)
    # Records of variants this plan does not know (an orchestrator started with an older plan, or
    # a variant since renamed) are kept, not dropped: a report only ever adds what it measured.
    known = {v.name for v in variants}
    records += [r for name, r in old.items() if name not in known]
    _deviations(records)
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(records, indent=1, default=float) + "\n")
    (out / "fidelity_preparation.json").write_text(json.dumps(preparation(records), indent=1) + "\n")
    (out / "fidelity.md").write_text(table(records))
    _into_benchmarks_md(table(records))
    try:
        plot(records, out / "fidelity.png")
    except Exception as exc:
        print(f"fidelity: no plot: {exc}", flush=True)
    return records


def _into_benchmarks_md(text: str) -> None:
    """The table, also between the markers of BENCHMARKS.md (numbers there come from here)."""
    import re

    doc = HERE.parent / "BENCHMARKS.md"
    begin, end = "<!-- fidelity-table -->", "<!-- /fidelity-table -->"
    if doc.exists() and begin in doc.read_text():
        body = re.sub(re.escape(begin) + ".*?" + re.escape(end), lambda _: f"{begin}\n{text}{end}",
                      doc.read_text(), flags=re.S)
        doc.write_text(body)


def _reference(records: list[dict[str, Any]]) -> tuple[dict[int, dict], str]:
    """The full-fidelity record per seed (the 5e-7 s pull where it has finished, else the
    validated larger step of :data:`VALIDATED_PULL_DTS`), and a phrase saying which."""
    ref: dict[int, dict] = {}
    for r in sorted((r for r in records if r["full_fidelity"]), key=lambda r: -r["dt"]):
        ref[r["seed"]] = r
    steps = sorted({_fmt(r["dt"]) for r in ref.values()})
    basis = f"1 N/s, pulled at dt {', '.join(steps)} s" if ref else "none"
    return ref, basis


def _deviations(records: list[dict[str, Any]]) -> None:
    # A fork against its own packing's run (same fill, pulled at 40 N/s with the packing's step).
    by_name = {r["variant"]: r for r in records}
    for r in records:
        src = by_name.get(r["fork_of"] or "")
        for k in ("F_pf_first_motion", "F_pf_escape"):
            r[f"vs_source_{k}"] = ((r[k] - src[k]) / src[k] if src is not None and r.get(k) and src.get(k)
                                   else None)
    ref, basis = _reference(records)
    if not ref:
        return
    mean = {k: float(np.mean([r[k] for r in ref.values() if r.get(k) is not None]))
            for k in ("F_pf_first_motion", "F_pf_escape", "packing_fraction", "TP0_at_F") if
            any(r.get(k) is not None for r in ref.values())}
    for r in records:
        same = ref.get(r["seed"]) if r["prep"] == REFERENCE_PREP and r["youngs_scale"] == 1.0 and r["fork_of"] \
            and "_dt5e-7_" in (r["fork_of"] or "") else None
        r["reference_basis"] = basis
        r["compared_with"] = "same packing" if same else "mean over reference seeds"
        for k, m in mean.items():
            base = same[k] if same is not None and same.get(k) is not None else m
            val = r.get(k)
            r[f"dev_{k}"] = (val - base) / base if val is not None and base else None


def table(records: list[dict[str, Any]]) -> str:
    def pc(x):
        return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:+.1f} %"

    def g(x, f="{:.4g}"):
        return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f.format(x)

    basis = records[0].get("reference_basis", "none") if records else "none"
    lines = [f"Reference: full fidelity ({basis}). Forces in F_0 of each run's packing. 'vs own packing': a fork against "
             "the run that made its packing (40 N/s, the packing's step); 'vs reference': against the same packing's "
             "reference pull for forks of a reference packing, else against the mean over reference seeds.", "",
             "| variant | Y scale | dt (s) | rate (N/s) | seed | phi | F_pf first / escape (F_0) | vs own packing "
             "(40 N/s) | vs reference | rise at 0.5 / 0.9 F_esc (D_i) | N_b before | F_w at escape (F_0) "
             "| TP0 at 10 F_0 | loads at rest: floor / intruder-floor / beads on intruder / side wall (N) | steps "
             "| wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in records:
        lines.append(
            f"| {r['variant']} | {_fmt(r['youngs_scale'])} | {_fmt(r['dt'])} | {_fmt(r['pull_rate'])} | {r['seed']} "
            f"| {g(r['packing_fraction'])} | {g(r['F_pf_first_motion'], '{:.2f}')} / {g(r['F_pf_escape'], '{:.2f}')} "
            f"| {pc(r.get('vs_source_F_pf_first_motion'))} / {pc(r.get('vs_source_F_pf_escape'))} "
            f"| {pc(r.get('dev_F_pf_first_motion'))} / {pc(r.get('dev_F_pf_escape'))} "
            f"| {g(r.get('rise_at_0.5_escape'), '{:.2e}')} / {g(r.get('rise_at_0.9_escape'), '{:.2e}')} "
            f"| {g(r.get('N_b_before_failure'), '{:.3f}')} | {g(r.get('F_w_at_escape'), '{:.2f}')} "
            f"| {g(r.get('TP0_at_F'), '{:.1f}')} | {_loads(r)} | {r['steps']:.3g} | {r['wall_s']:.0f} |")
    prep = preparation(records)
    for key, n, what in (("quantities", prep["packings"], f"of the '{prep['prep']}' fill"),
                         ("quantities_all_preps", prep["packings_all_preps"],
                          f"of every fill together ({', '.join(prep['preps'])})")):
        if n < 3:
            continue
        lines += ["", f"What the fill decides: {n} independent full-stiffness packings {what}, 40 N/s pulls; "
                      "Pearson r of F_pf with each quantity at rest, and its p-value.", "",
                  "| quantity at rest | r with first motion (p) | r with escape (p) | range over the packings |",
                  "|---|---|---|---|"]
        for q in prep[key]:
            lines.append(f"| {q['quantity']} | {q['r_first_motion']:+.2f} ({q['p_first_motion']:.3f}) | "
                         f"{q['r_escape']:+.2f} ({q['p_escape']:.3f}) | {q['min']:.4g} .. {q['max']:.4g} |")
    if prep["fill_candidates"]:
        lines += ["", "The fill's knobs one at a time, against the study's fill at the same settings (pour 1e-6 s, "
                      "pull 2e-6 s at 40 N/s; group study_candidate):", "",
                  "| fill | changed | fills | F_pf first / escape (F_0) | vs the study fill: first / escape "
                  "(in sd of its fills) | phi | floor load (N) |", "|---|---|---|---|---|---|---|"]
        for c in prep["fill_candidates"]:
            f, e = c["F_pf_first_motion"], c["F_pf_escape"]
            lines.append(f"| {c['prep']} | {', '.join(f'{k} = {v}' for k, v in c['overrides'].items())} | {c['n']} | "
                         f"{f['mean']:.2f} / {e['mean']:.2f} | {100 * f['rel_diff']:+.1f} % ({f['diff_in_sd']:+.1f}) / "
                         f"{100 * e['rel_diff']:+.1f} % ({e['diff_in_sd']:+.1f}) | {c['packing_fraction']['mean']:.4f} | "
                         f"{c['floor_load']:.2f} |")
        base = prep["fill_candidates"][0]["F_pf_escape"]
        lines.append(f"| hold (the study's) | - | {prep['fill_candidates'][0]['n_reference']} | escape "
                     f"{base['reference_mean']:.2f} (sd {base['reference_sd']:.2f}) | - | - | - |")
    return "\n".join(lines) + "\n"


def _loads(r: dict[str, Any]) -> str:
    st = r.get("stress_state_N") or {}
    keys = ("floor_load", "intruder_floor_load", "beads_on_intruder", "side_wall_load")
    return " / ".join(f"{st[k]:.2f}" if k in st else "-" for k in keys)


#: Quantities at rest whose link with F_pf the preparation study reads (stress-state keys or
#: record keys).
AT_REST = ("beads_on_intruder", "intruder_floor_load", "side_wall_load", "floor_load", "packing_fraction",
           "n_beads", "coordination_number")


def at_rest(r: dict[str, Any], key: str) -> Any:
    """A quantity of the packing at rest from a record: a load (its ``stress_state_N``) or a
    top-level field (packing fraction, beads, coordination number); None if absent."""
    return (r.get("stress_state_N") or {}).get(key, r.get(key))


def preparation(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Across independent full-stiffness packings (one record per fill: the packing run itself,
    pulled at 40 N/s), how F_pf goes with each quantity at rest (Pearson r and its p-value):
    over the fills of the study's own preparation (:data:`REFERENCE_PREP`, like for like:
    ``quantities``) and over every preparation together (``quantities_all_preps``: another
    preparation can shift F_pf by other means, which hides what decides it within one)."""
    seen, fills = set(), []
    for r in records:
        if r["fork_of"] is None and r["youngs_scale"] == 1.0 and r["pull_rate"] == PACK_RATE:
            # the pull's step does not change the fill: one record per (preparation, pour step, seed)
            key = (r["prep"], r.get("pour_dt", r["run_dt"]), r["seed"], r.get("backend", "numba"))
            if key not in seen:
                seen.add(key)
                fills.append(r)
    same = [r for r in fills if r["prep"] == REFERENCE_PREP]
    return {"packings": len(same), "variants": [r["variant"] for r in same], "prep": REFERENCE_PREP,
            "quantities": _correlations(same), "packings_all_preps": len(fills),
            "preps": sorted({r["prep"] for r in fills}), "quantities_all_preps": _correlations(fills),
            "fill_candidates": fill_candidates(records)}


def _correlations(fills: list[dict[str, Any]]) -> list[dict[str, Any]]:
    from scipy import stats

    out = []
    fm = np.array([r["F_pf_first_motion"] for r in fills], float)
    es = np.array([r["F_pf_escape"] for r in fills], float)
    for q in AT_REST:
        v = np.array([math.nan if (x := at_rest(r, q)) is None else x for r in fills], float)
        ok = np.isfinite(v) & np.isfinite(fm) & np.isfinite(es)
        if ok.sum() < 3 or np.ptp(v[ok]) == 0:
            continue
        r1, p1 = stats.pearsonr(v[ok], fm[ok])
        r2, p2 = stats.pearsonr(v[ok], es[ok])
        out.append({"quantity": q, "n": int(ok.sum()), "r_first_motion": float(r1),
                    "p_first_motion": float(p1), "r_escape": float(r2), "p_escape": float(p2),
                    "min": float(v[ok].min()), "max": float(v[ok].max())})
    return out


def fill_candidates(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each fill of :data:`FILL_CANDIDATES` against the study's own fill at the same settings
    (pour 1e-6 s, pull 2e-6 s at 40 N/s: group ``study_candidate``): means, and the difference
    in units of the spread between the reference fills (sd)."""
    base = [r for r in records if r["group"] == "study_candidate" and r["fork_of"] is None]
    out = []
    for prep in FILL_CANDIDATES:
        rs = [r for r in records if r["group"] == "prep_fill" and r["prep"] == prep]
        if not rs or len(base) < 2:
            continue
        row: dict[str, Any] = {"prep": prep, "overrides": {k: v for k, v in PREPS[prep].items() if PREPS["hold"].get(k) != v},
                               "n": len(rs), "n_reference": len(base), "seeds": sorted(r["seed"] for r in rs)}
        for key in ("F_pf_first_motion", "F_pf_escape", "packing_fraction"):
            ref = [r[key] for r in base if r.get(key) is not None]
            got = [r[key] for r in rs if r.get(key) is not None]
            sd = float(np.std(ref, ddof=1))
            row[key] = {"mean": float(np.mean(got)), "reference_mean": float(np.mean(ref)), "reference_sd": sd,
                        "rel_diff": float(np.mean(got) / np.mean(ref) - 1),
                        "diff_in_sd": float((np.mean(got) - np.mean(ref)) / sd) if sd > 0 else math.nan}
        row["floor_load"] = float(np.mean([x for r in rs if (x := at_rest(r, "floor_load")) is not None] or [math.nan]))
        out.append(row)
    return out


def plot(records: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    prefix, against = "dev_", "the reference"
    pts = [r for r in records if r.get("dev_F_pf_escape") is not None]
    if not pts:  # no reference pull yet: each fork against its own packing's 40 N/s run
        prefix, against = "vs_source_", "its packing's 40 N/s run"
        pts = [r for r in records if r.get("vs_source_F_pf_escape") is not None]
    if not pts:
        return
    groups = sorted({r["group"] for r in pts})
    # categories, not a scale: a qualitative map, one distinct colour per group
    colours = dict(zip(groups, plt.cm.tab20(np.linspace(0, 1, max(len(groups), 2)))))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=False, constrained_layout=True)
    for ax, key, title in zip(axes, (prefix + "F_pf_first_motion", prefix + "F_pf_escape"), ("first motion", "escape")):
        for grp in groups:
            sel = [r for r in pts if r["group"] == grp and r.get(key) is not None]
            ax.scatter([r["steps"] for r in sel], [100 * r[key] for r in sel], color=colours[grp], label=grp)
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.axhspan(-5, 5, color="0.9", zorder=0, label="within 5 %")
        ax.set_xscale("log")
        # steps, not wall time: these runs shared the cores with others (see BENCHMARKS.md)
        ax.set_xlabel("cost: time steps of the run (a fork: its pull only)")
        ax.set_ylabel(f"deviation of F_pf at {title} (%)")
        ax.set_title(f"F_pf at {title} against {against}", fontsize=9)
    axes[1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))  # outside: no point hidden
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _mean(rs: list[dict[str, Any]], key: str) -> float:
    vals = [r[key] for r in rs if r.get(key) is not None]
    return float(np.mean(vals)) if vals else math.nan


def _spread(rs: list[dict[str, Any]], key: str) -> str:
    vals = [r[key] for r in rs if r.get(key) is not None]
    return f"{min(vals):.1f}-{max(vals):.1f}" if len(vals) > 1 else (f"{vals[0]:.1f}" if vals else "-")


def _cost(rs: list[dict[str, Any]]) -> str:
    """Steps and wall time per run, by the CPU the runs ran on."""
    by: dict[str, list[dict[str, Any]]] = {}
    for r in rs:
        by.setdefault(r.get("cpu", "?"), []).append(r)
    parts = [f"{_mean(g, 'wall_s') / 60:.0f} min wall on {cpu} ({len(g)} runs, one thread each, two at once on "
             "two cores)" for cpu, g in by.items()]
    return f"{_mean(rs, 'steps'):.3g} steps per run, " + "; ".join(parts)


def _against(rs: list[dict[str, Any]], ref: dict[int, dict], basis: str) -> str:
    es, ref_es = _mean(rs, "F_pf_escape"), _mean(list(ref.values()), "F_pf_escape")
    fm, ref_fm = _mean(rs, "F_pf_first_motion"), _mean(list(ref.values()), "F_pf_first_motion")
    vals = [r["F_pf_escape"] for r in ref.values()]
    known = (f", escape known to +-{np.std(vals, ddof=1) / math.sqrt(len(vals)) / np.mean(vals) * 100:.0f} %"
             if len(vals) > 1 else "")
    return (f"against the mean of full fidelity ({basis}; {len(ref)} fills: {ref_fm:.1f} / {ref_es:.1f} F_0{known}): "
            f"{100 * (fm / ref_fm - 1):+.0f} % at first motion, {100 * (es / ref_es - 1):+.0f} % at escape")


def _paired_rate(records: list[dict[str, Any]], ref: dict[int, dict]) -> str | None:
    """The pull rate alone: each full-fidelity pull against faster pulls of the same packing at
    the same step (first motion / escape, seed by seed)."""
    by = {r["variant"]: r for r in records}
    parts = []
    for rate in (5.0, 10.0, PACK_RATE):
        devs = []
        for r in sorted(ref.values(), key=lambda r: r["seed"]):
            fast = by.get(f"{r['fork_of']}__r{_fmt(rate)}_dt{_fmt(r['dt'])}")
            if fast:
                devs.append(f"{100 * (fast['F_pf_first_motion'] / r['F_pf_first_motion'] - 1):+.1f} / "
                            f"{100 * (fast['F_pf_escape'] / r['F_pf_escape'] - 1):+.1f} %")
        if devs:
            parts.append(f"{_fmt(rate)} N/s {', '.join(devs)}")
    if not parts:
        return None
    return ("the pull rate alone, on the same packings against their 1 N/s pull (first motion / escape, seed by "
            "seed): " + "; ".join(parts))


def _fills_to_resolve(study: list[dict[str, Any]], full: list[dict[str, Any]], within: float = 0.05) -> str | None:
    """How many fills per side a comparison of mean escape forces needs to tell ``within`` (5 %)
    at 95 %: the half-width 1.96 sd sqrt(2 / n) of the difference of two means of n fills each,
    with sd the pooled spread between fills, must not exceed ``within`` of the mean."""
    a = [r["F_pf_escape"] for r in study if r.get("F_pf_escape")]
    b = [r["F_pf_escape"] for r in full if r.get("F_pf_escape")]
    if len(a) < 2 or len(b) < 2:
        return None
    pooled = math.sqrt(((len(a) - 1) * np.var(a, ddof=1) + (len(b) - 1) * np.var(b, ddof=1)) / (len(a) + len(b) - 2))
    mean = float(np.mean(b))
    n = math.ceil(2.0 * (1.96 * pooled / (within * mean)) ** 2)
    cost_h = n * (_mean(full, "wall_s") + _mean(study, "wall_s")) / 3600.0
    return (f"telling {100 * within:.0f} % on the mean escape force apart from the spread between fills (pooled sd "
            f"{pooled:.1f} F_0, {100 * pooled / mean:.0f} % of the full-fidelity mean) takes about {n} fills per "
            f"side at 95 %: about {cost_h:.0f} core-hours at these runs' wall times")


def preset_fidelity(records: list[dict[str, Any]]) -> dict[str, Any]:
    """What ``granfail config --preset NAME`` says about each preset, from the finished records."""
    ref, basis = _reference(records)
    demo = [r for r in records if r["group"] == "demo_preset" and r["fork_of"] is None]
    study = [r for r in records if r["group"] == "study_preset" and r["fork_of"] is None]
    date = time.strftime("%Y-%m-%d")
    out: dict[str, Any] = {}
    for name, rs in (("demo", demo), ("study", study)):
        if not rs:
            continue
        es = [r["F_pf_escape"] for r in rs if r.get("F_pf_escape")]
        lines = [f"F_pf first motion / escape {_mean(rs, 'F_pf_first_motion'):.1f} / {_mean(rs, 'F_pf_escape'):.1f} F_0, "
                 f"mean of {len(rs)} fill{'s' if len(rs) > 1 else ''} (escape {_spread(rs, 'F_pf_escape')}"
                 + (f", sd {np.std(es, ddof=1):.1f}: the mean of {len(es)} fills is known to "
                    f"+-{np.std(es, ddof=1) / math.sqrt(len(es)) / np.mean(es) * 100:.0f} %" if len(es) > 1 else "") + ")"]
        if ref:
            lines.append(_against(rs, ref, basis))
            creep = _mean(list(ref.values()), "rise_at_0.5_escape")
            lines.append(f"rise at half the escape force {_mean(rs, 'rise_at_0.5_escape'):.2g} D_i, full fidelity "
                         f"{creep:.2g} D_i")
        else:
            lines.append("against the full-fidelity run (1 N/s): not measured yet (benchmarks/fidelity.py)")
        if name == "study" and ref and (pr := _paired_rate(records, ref)):
            lines.append(pr)
        if name == "study" and ref and (rq := _fills_to_resolve(rs, list(ref.values()))):
            lines.append(rq)
        fast = [r for r in records if r["group"] == "study_candidate" and r["fork_of"] is None]
        if name == "study" and fast and ref:
            full = list(ref.values())
            fm, es = _mean(fast, "F_pf_first_motion"), _mean(fast, "F_pf_escape")
            lines.append(f"the same settings pulled at 40 N/s ({len(fast)} fills, the preset until 2026-12-17): mean "
                         f"{fm:.1f} / {es:.1f} F_0, {100 * (fm / _mean(full, 'F_pf_first_motion') - 1):+.0f} % / "
                         f"{100 * (es / _mean(full, 'F_pf_escape') - 1):+.0f} % from the full-fidelity mean")
        lines.append(f"cost {_cost(rs)}; {date}")
        out[name] = {"lines": lines}
    if ref:
        full = list(ref.values())
        packings = [r for r in records if r["variant"] in {f["fork_of"] for f in full}]
        out["reference"] = {"lines": [
            f"{len(full)} full-fidelity fills ({basis}): F_pf first motion / escape "
            + ", ".join(f"{r['F_pf_first_motion']:.1f} / {r['F_pf_escape']:.1f}" for r in full) + " F_0",
            f"the pull to escape {_cost(full)} at its step; at 5e-7 s it is "
            f"{max(r['dt'] for r in full) / FULL_DT:.0f} times the steps; the fill and relaxation (5e-7 s) about "
            f"{_mean(packings, 'steps') - _mean(packings, 'pull_steps'):.3g} steps"]}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, default=DEFAULT_RUNS, help=f"run folder (default {DEFAULT_RUNS})")
    ap.add_argument("--jobs", type=int, default=2, help="runs at once (one core each)")
    ap.add_argument("--only", nargs="+", default=["*"], metavar="PATTERN", help="variants to run (fnmatch)")
    ap.add_argument("--list", action="store_true", help="print the plan and the state of each run")
    ap.add_argument("--report", action="store_true", help="only measure what has finished")
    ap.add_argument("--export", action="store_true",
                    help=f"write the finished packings (those of --only), small, into {PACKINGS} (to commit) and stop")
    ap.add_argument("--write-presets", action="store_true",
                    help="also write what each preset costs and deviates into granfail's preset_fidelity.json "
                         "(shown by granfail config --preset NAME)")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs {args.jobs}: must be at least 1")
    variants = plan()
    chosen = [v for v in variants if any(fnmatch.fnmatch(v.name, p) for p in args.only)]
    if args.list:
        for v in variants:
            print(f"{_state(args.runs, v):8s} {v.group:13s} {v.name}")
        return 0
    for name in import_packings(args.runs, variants):
        print(f"fidelity: {name}: the committed packing ({PACKINGS.name}/{name}.h5) copied into {args.runs}")
    if args.export:
        for v in chosen:  # (--only picks which)
            if v.source is None and _state(args.runs, v) == "done":
                print(f"fidelity: exported {export_packing(_run_file(args.runs, v), PACKINGS / f'{v.name}.h5')}")
        return 0
    if not args.report:
        execute(chosen, args.runs, args.jobs, on_done=lambda: report(variants, args.runs))
    records = report(variants, args.runs)
    print(table(records))
    if args.write_presets:
        from granfail import config

        config.PRESET_FIDELITY_FILE.write_text(json.dumps(preset_fidelity(records), indent=1) + "\n")
        print(f"fidelity: wrote {config.PRESET_FIDELITY_FILE}")
        doc = HERE.parent / "docs" / "protocol.md"
        text, begin, end = doc.read_text(), config.PRESET_NOTES_BEGIN, config.PRESET_NOTES_END
        head, _, rest = text.partition(begin)
        _, found, tail = rest.partition(end)
        if not found:
            raise SystemExit(f"fidelity: {doc} has no {begin} ... {end} block")
        doc.write_text(head + begin + config.preset_notes_markdown() + end + tail)
        print(f"fidelity: wrote the preset notes into {doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
