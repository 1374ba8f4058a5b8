"""
How much of the pull the side wall carries
==========================================

``F_w``, the vertical force of the beads on the side wall (averaged over 0.13 time units, SPEC
section 5), and ``F_p - F_w``, what the rest of the bed takes, against the pull force: for
several filling heights ``H`` in the narrow column (``D_c = 1.49 D_i``) and for both column
diameters at the tallest bed. One colour per ``H``, one line style per ``D_c``. The runs are
points of the study (Table 1 friction, the first fill) and are shared with
``failure_force_vs_height.py``: whichever script comes first makes them.

    python examples/wall_support.py [--quick] [--backend numba|liggghts] [--out DIR]
"""

# %%
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402

from _gallery import parser, plt, pull_until_escape, save, study_grid, study_run  # noqa: E402
from granfail.plots import run_scales  # noqa: E402


def main(argv=None):
    args = parser(__doc__.strip().splitlines()[0]).parse_args(argv)
    if args.run is not None:
        raise SystemExit("wall_support.py makes its own runs (several H and D_c); --run is not used")
    grid = study_grid(args.quick)
    all_heights = grid["scene.fill_height"]
    heights = tuple(all_heights) if args.quick else (1.8, 3.0, 4.18)
    diameters = (1.49, 1.75)
    runs = [(1.49, h) for h in heights] + [(1.75, heights[-1])]

    # %%
    # One run per (D_c, H): the study's run of that point, made on first use.
    colours = dict(zip(heights, plt.get_cmap("viridis")(np.linspace(0.0, 0.85, len(heights)))))
    styles = dict(zip(diameters, ("-", "--")))
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 4), sharex=True, constrained_layout=True)
    for dc, h in runs:
        rf = study_run(args, {"scene.column_diameter": dc, "scene.fill_height": h, "scene.friction": "table1",
                              "seed": grid["seed"][0]})
        sc = run_scales(rf)
        pull = pull_until_escape(rf)
        fp_n = rf.series["F_p"][pull]
        fw_n = rf.windowed()["F_w"][pull]  # z-component of the beads' force on the side wall (SPEC section 5)
        label = f"D_c = {dc:g}, H = {h:g} D_i"
        axes[0].plot(sc.to_force(fp_n), sc.to_force(fw_n), styles[dc], color=colours[h], label=label)
        axes[1].plot(sc.to_force(fp_n), sc.to_force(fp_n - fw_n), styles[dc], color=colours[h], label=label)
    axes[0].set_ylabel("F_w / F_0 (z-force of the beads on the side wall)")
    axes[1].set_ylabel("(F_p - F_w) / F_0")
    for ax in axes:
        ax.set_xlabel("F_p / F_0")
        ax.axhline(0, color="0.6", lw=0.6)
    axes[0].legend(fontsize=7)
    fig.suptitle("each run up to its escape; F_0 of its own packing", fontsize=9)
    return save(fig, args, "wall_support")


if __name__ == "__main__":
    main()
