"""
Structure sizes and Betti numbers against the pull force
========================================================

For several thresholds ``theta`` (colour bar, in units of the mean normal force), the Betti
numbers ``beta_0(theta)`` (clusters) and ``beta_1(theta)`` (loops) of the force network, and the
mean structure size ``S_c(theta)``: the number of contacts with a force of at least ``theta``
per cluster or loop (SPEC section 6). Log scales: both span decades across the thresholds.

    python examples/structure_sizes.py [--quick] [--backend numba|liggghts] [--out DIR]
"""

# %%
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402
from matplotlib import cm, colors  # noqa: E402

from _gallery import ensure_run, mark_failure, parser, ph_table, plt, save  # noqa: E402
from granfail.plots import run_scales  # noqa: E402

THRESHOLDS = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0)


def main(argv=None):
    args = parser(__doc__.strip().splitlines()[0]).parse_args(argv)
    rf = ensure_run(args)
    sc = run_scales(rf)
    table = ph_table(rf, THRESHOLDS)
    pull = np.isfinite(table["F_p"]) & (table["F_p"] > 0)
    fp = sc.to_force(table["F_p"][pull])

    # %%
    norm = colors.LogNorm(min(THRESHOLDS), max(THRESHOLDS))
    cmap = plt.get_cmap("viridis")
    fig, axes = plt.subplots(2, 2, figsize=(8.5, 6.5), sharex=True, constrained_layout=True)
    for row, (k, what) in enumerate(((0, "clusters"), (1, "loops"))):
        for t in THRESHOLDS:
            colour = cmap(norm(t))
            betti = table[f"beta{k}_theta{t:g}"][pull]
            size = table[f"S_c{k}_theta{t:g}"][pull]
            axes[row, 0].plot(fp, np.where(betti > 0, betti, np.nan), color=colour, lw=1.2)
            axes[row, 1].plot(fp, np.where(size > 0, size, np.nan), color=colour, lw=1.2)
        axes[row, 0].set_ylabel(f"beta_{k}(theta): {what} (dimensionless)")
        axes[row, 1].set_ylabel(f"S_c: contacts per {what[:-1]} (dimensionless)")
        for ax in axes[row]:
            ax.set_yscale("log")
            mark_failure(ax, rf, sc.to_force)
    for ax in axes[1]:
        ax.set_xlabel("F_p / F_0")
    cb = fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), ax=axes, label="threshold theta (units of F_n,a)")
    cb.set_ticks(THRESHOLDS, labels=[f"{t:g}" for t in THRESHOLDS])
    cb.minorticks_off()
    fig.suptitle("dotted: first motion; dashed: escape", fontsize=9)
    return save(fig, args, "structure_sizes")


if __name__ == "__main__":
    main()
