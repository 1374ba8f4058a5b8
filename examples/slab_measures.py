"""
The bed slab by slab
====================

The force network cut into the five horizontal slabs of SPEC section 6 (z in D_i: [0, 1),
[1, 1.72), [1.72, 2.44), [2.44, 3.16), [3.16, 4.18]): the beta_0 total persistence per particle of
the slab, and the Wasserstein distance of degree 2 between the beta_0 diagrams of consecutive
snapshots, per particle, against the pull force. One colour per slab, kept in both panels.

    python examples/slab_measures.py [--quick] [--backend numba|liggghts] [--out DIR]
"""

# %%
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402

from _gallery import ensure_run, mark_failure, parser, ph_table, plt, save  # noqa: E402
from granfail.plots import run_scales  # noqa: E402

SLABS = ("[0, 1)", "[1, 1.72)", "[1.72, 2.44)", "[2.44, 3.16)", "[3.16, 4.18]")


def main(argv=None):
    args = parser(__doc__.strip().splitlines()[0]).parse_args(argv)
    rf = ensure_run(args)
    sc = run_scales(rf)
    table = ph_table(rf)
    pull = np.isfinite(table["F_p"]) & (table["F_p"] > 0)
    fp = sc.to_force(table["F_p"][pull])

    # %%
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, len(SLABS)))
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.8), sharex=True, constrained_layout=True)
    for s, (label, colour) in enumerate(zip(SLABS, colours)):
        if table[f"slab{s}_Np"][pull].max() == 0:
            continue  # a slab above this bed
        axes[0].plot(fp, table[f"slab{s}_TP0_per_Np"][pull], "-o", ms=3, color=colour, label=f"z in {label}")
        d = table[f"slab{s}_dW0_per_Np"][pull]
        axes[1].plot(fp, np.where(d > 0, d, np.nan), "-o", ms=3, color=colour)
    axes[0].set_ylabel("beta_0 TP / N_p (units of F_n,a)")
    axes[1].set_ylabel("d_W2(beta_0, previous) / N_p (units of F_n,a)")
    axes[1].set_yscale("log")
    for ax in axes:
        ax.set_xlabel("F_p / F_0")
        mark_failure(ax, rf, sc.to_force)
    axes[0].legend(fontsize=7, title="slab (D_i)", title_fontsize=7)
    fig.suptitle("per slab; dotted: first motion, dashed: escape", fontsize=9)
    return save(fig, args, "slab_measures")


if __name__ == "__main__":
    main()
