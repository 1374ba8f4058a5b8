"""
The road to failure
===================

How the reference column gets to failure as the pull force ``F_p`` rises (SPEC section 5): the
intruder's height above its start, the mean normal and tangential contact forces ``F_n,a`` and
``F_t,a``, and the mean ratio ``F_t / F_n`` of the contacts, all in the units of SPEC section 4
(``D_i``, ``F_0``). Dotted lines: first motion; dashed: escape.

    python examples/road_to_failure.py [--quick] [--backend numba|liggghts] [--out DIR]
"""

# %%
# The run: made on first use (the study preset on the reference column; ``--quick``: a small
# softened column), then read from its run file.
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _gallery import ensure_run, mark_failure, parser, plt, pull_until_escape, save  # noqa: E402
from granfail.plots import run_scales  # noqa: E402


def main(argv=None):
    args = parser(__doc__.strip().splitlines()[0]).parse_args(argv)
    rf = ensure_run(args)
    sc = run_scales(rf)
    raw, w = rf.series, rf.windowed()
    pull = pull_until_escape(rf)
    fp = sc.to_force(raw["F_p"][pull])
    z0 = rf.events["pull_start"]["z0"]

    # %%
    # Four panels against F_p / F_0; the failure forces of the run marked on each.
    panels = [(sc.to_length(raw["z_intruder"][pull] - z0), "intruder rise (D_i)"),
              (sc.to_force(w["F_n_a"][pull]), "F_n,a / F_0"),
              (sc.to_force(w["F_t_a"][pull]), "F_t,a / F_0"),
              (w["Ft_over_Fn"][pull], "mean F_t / F_n (dimensionless)")]
    fig, axes = plt.subplots(2, 2, figsize=(8, 6), sharex=True, constrained_layout=True)
    for ax, (y, label) in zip(axes.flat, panels):
        ax.plot(fp, y, lw=1.2, color="C0")
        ax.set_ylabel(label)
        mark_failure(ax, rf, sc.to_force, legend=True)
    axes[0, 0].set_yscale("symlog", linthresh=1e-4)
    axes[0, 0].set_ylim(bottom=0.0)
    axes[0, 0].legend(fontsize=8, loc="upper left")
    for ax in axes[1]:
        ax.set_xlabel("F_p / F_0")
    fig.suptitle(f"road to failure ({rf.backend}, {rf.summary['n_beads']} beads)", fontsize=10)
    return save(fig, args, "road_to_failure")


if __name__ == "__main__":
    main()
