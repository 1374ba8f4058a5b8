"""
The same run on both backends
=============================

One short softened pull-out on the native Numba engine and on LIGGGHTS, side by side: the
intruder's rise against the pull force (each run's own packing: the two engines pour alike but
not identically), and the distribution of the normal contact forces of the relaxed bed, in
units of each bed's mean normal force. ``--backend`` is not used: the script runs both.

    python examples/backends_side_by_side.py [--quick] [--out DIR]
"""

# %%
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402

from _gallery import ensure_run, mark_failure, parser, plt, pull_until_escape, save  # noqa: E402
import granfail  # noqa: E402
from granfail.plots import run_scales  # noqa: E402


def main(argv=None):
    args = parser(__doc__.strip().splitlines()[0]).parse_args(argv)
    backends = [b for b in ("numba", "liggghts") if b in granfail.available_backends()
                and (b != "liggghts" or shutil.which("liggghts"))]
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 4), constrained_layout=True)
    for colour, backend in zip(("C0", "C3"), backends):
        args.backend = backend
        rf = ensure_run(args, name="side-by-side")
        sc = run_scales(rf)
        pull = pull_until_escape(rf)
        raw = rf.series
        rise = sc.to_length(raw["z_intruder"][pull] - rf.events["pull_start"]["z0"])
        s = rf.summary
        axes[0].plot(sc.to_force(raw["F_p"][pull]), rise, color=colour,
                     label=f"{backend}: {s['n_beads']} beads, phi {s['packing_fraction']:.3f}")
        mark_failure(axes[0], rf, sc.to_force, color=colour)
        fn = rf.snapshot(0).contacts.normal_magnitude
        fn = fn[fn > 0] / fn.mean()
        axes[1].hist(fn, bins=np.linspace(0, 5, 41), density=True, histtype="step", color=colour, lw=1.5,
                     label=f"{backend}: {len(fn)} contacts")
    if len(backends) < 2:
        axes[0].set_title("LIGGGHTS is not installed here: one backend only", fontsize=8)
    axes[0].set_yscale("symlog", linthresh=1e-3)
    axes[0].set_ylim(bottom=0)
    axes[0].set_xlabel("F_p / F_0")
    axes[0].set_ylabel("intruder rise (D_i)")
    axes[0].legend(fontsize=7)
    axes[1].set_yscale("log")
    axes[1].set_xlabel("normal contact force / mean (dimensionless)")
    axes[1].set_ylabel("probability density")
    axes[1].legend(fontsize=7)
    fig.suptitle("dotted: first motion; dashed: escape", fontsize=9)
    return save(fig, args, "backends_side_by_side")


if __name__ == "__main__":
    main()
