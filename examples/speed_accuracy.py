"""
What a cheaper setting costs in accuracy
========================================

The speed/accuracy trade of SPEC section 7 on the reference column, from the records of
``benchmarks/fidelity.py`` (``benchmarks/results/fidelity.json``): for each cheaper setting
(softer moduli, larger time step, faster pull, another preparation) the deviation of ``F_pf`` at
first motion and at escape against its cost in time steps. Each fork is compared with the
full-fidelity pull of its own packing once that has run, until then with the run that made its
packing (40 N/s); the grey band is +-5 %.

    python examples/speed_accuracy.py [--quick] [--out DIR] [--records FILE]
"""

# %%
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402

from _gallery import parser, plt, save  # noqa: E402

RECORDS = Path(__file__).resolve().parent.parent / "benchmarks" / "results" / "fidelity.json"


def main(argv=None):
    p = parser(__doc__.strip().splitlines()[0])
    p.add_argument("--records", type=Path, default=RECORDS, help="fidelity.json of benchmarks/fidelity.py")
    args = p.parse_args(argv)
    records = json.loads(args.records.read_text())
    prefix = "dev_" if any(r.get("dev_F_pf_escape") is not None for r in records) else "vs_source_"
    against = "the full-fidelity pull" if prefix == "dev_" else "the 40 N/s run of the same packing"
    pts = [r for r in records if r.get(prefix + "F_pf_escape") is not None]
    groups = sorted({r["group"] for r in pts})
    colours = dict(zip(groups, plt.get_cmap("viridis")(np.linspace(0.0, 0.9, max(len(groups), 1)))))

    # %%
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 4), constrained_layout=True)
    for ax, key, title in zip(axes, ("F_pf_first_motion", "F_pf_escape"), ("first motion", "escape")):
        for g in groups:
            sel = [r for r in pts if r["group"] == g]
            ax.scatter([r["steps"] for r in sel], [100 * r[prefix + key] for r in sel], color=colours[g], label=g)
        ax.axhspan(-5, 5, color="0.9", zorder=0)
        ax.axhline(0, color="0.5", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlabel("cost: time steps (a fork: its pull only)")
        ax.set_ylabel(f"deviation of F_pf at {title} (%)")
    axes[1].legend(fontsize=8, title="varied", title_fontsize=8)
    fig.suptitle(f"against {against} ({len(pts)} runs)", fontsize=9)
    return save(fig, args, "speed_accuracy")


if __name__ == "__main__":
    main()
