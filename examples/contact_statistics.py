"""
Sliding and breaking contacts, and the bed's agitation
======================================================

Three measures of SPEC section 5 against the pull force: ``N_s``, the fraction of contacts at
the Coulomb limit (thin: each sample, thick: its running average), ``N_b``, the fraction of
contacts broken during a window of 0.84 time units, and ``E_k / E_p``, the beads' kinetic over
potential energy (log scale: it spans decades as the bed fails).

    python examples/contact_statistics.py [--quick] [--backend numba|liggghts] [--out DIR]
"""

# %%
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402

from _gallery import ensure_run, mark_failure, parser, plt, pull_until_escape, save  # noqa: E402
from granfail.plots import run_scales  # noqa: E402


def main(argv=None):
    args = parser(__doc__.strip().splitlines()[0]).parse_args(argv)
    rf = ensure_run(args)
    sc = run_scales(rf)
    raw, w = rf.series, rf.windowed()
    pull = pull_until_escape(rf)
    fp = sc.to_force(raw["F_p"][pull])

    # %%
    fig, axes = plt.subplots(3, 1, figsize=(6, 7), sharex=True, constrained_layout=True)
    axes[0].plot(fp, raw["N_s"][pull], lw=0.6, color="C0", alpha=0.5, label="sample")
    axes[0].plot(fp, w["N_s"][pull], lw=1.6, color="C0", label="running average")
    axes[0].set_ylabel("N_s (dimensionless)")
    axes[0].legend(fontsize=8)
    axes[1].plot(fp, raw["N_b"][pull], lw=1.2, color="C1", drawstyle="steps-post")
    axes[1].set_ylabel("N_b (dimensionless)")
    ratio = np.where(raw["Ek_over_Ep"][pull] > 0, raw["Ek_over_Ep"][pull], np.nan)
    axes[2].semilogy(fp, ratio, lw=1.2, color="C2")
    axes[2].set_ylabel("E_k / E_p (dimensionless)")
    axes[2].set_xlabel("F_p / F_0")
    for ax in axes:
        mark_failure(ax, rf, sc.to_force)
    fig.suptitle("dotted: first motion; dashed: escape", fontsize=9)
    return save(fig, args, "contact_statistics")


if __name__ == "__main__":
    main()
