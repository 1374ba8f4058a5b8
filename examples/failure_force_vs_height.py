"""
The failure force against the filling height
============================================

``F_pf`` at escape (in ``F_0``) against the filling height ``H`` for both column diameters and
both friction sets of SPEC section 1, each point the mean over fills with the spread (min-max)
as error bars; the inset shows the shallow beds with the hydrostatic limit, the weight of the
whole bed in ``F_0`` units, ``D_c^2 H - 2/3`` (``D_c``, ``H`` in ``D_i``; our choice of the
limit: the pull lifts everything above the floor; in the wider column a shallow bed lets the
intruder out below it, without lifting the whole bed). Without ``--quick`` it also runs 3 mm beads
at ``D_c = 1.49`` and the reference case with each friction coefficient lowered alone (right).

    python examples/failure_force_vs_height.py [--quick] [--backend numba|liggghts] [--out DIR]
"""

# %%
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402
from matplotlib.ticker import NullFormatter, ScalarFormatter  # noqa: E402

from _gallery import parser, plt, run_config, save, study_folder, study_grid, sweep_progress  # noqa: E402
from granfail import config, scenes, study  # noqa: E402


#: The reference case (Table 1 friction, 5 mm beads) in the right panel, from the grid.
REFERENCE = "reference\n(Table 1)"


def extra_studies(base: dict, seeds: list) -> list[tuple[str, str, dict, dict]]:
    """The studies beside the grid, in the order of the figure, as ``(tag, label, base config,
    grid)``: the reference case with each friction coefficient lowered alone to its value in the
    lower set (Table 1's in brackets in the label; Table 1 for the others), then 3 mm beads at
    ``D_c = 1.49`` (about 4.8x the beads of the 5 mm column, the longest runs of the study). A
    Hertz contact lasts in proportion to the bead size, so the 3 mm runs take time
    steps smaller by 3/5: the same steps per impact in the pour and the same fraction of the
    Rayleigh step in the pull as the 5 mm runs."""
    out = []
    table1, low = scenes.FRICTION_SETS["table1"], scenes.FRICTION_SETS["low"]
    for pair, words in (("intruder_bead", "intruder-bead"), ("bead_bead", "bead-bead"), ("bead_side", "bead-wall")):
        out.append((f"mu_{pair}", f"\u03bc {words}\n{low[pair]:.2f} ({table1[pair]:.2f})", base,
                    {f"scene.mu_{pair}": [low[pair]], "seed": seeds}))
    small = 0.003
    scale = small / base["scene"]["bead_diameter"]
    sim = base["simulation"]
    steps = {k: float(f"{sim[k] * scale:.6g}") for k in ("dt", "pull_dt") if isinstance(sim[k], (int, float))}
    out.append(("3mm", "3 mm beads", config.merge(base, {"simulation": steps}),
                {"scene.bead_diameter": [small], "scene.column_diameter": [1.49], "seed": seeds}))
    return out


def main(argv=None):
    args = parser(__doc__.strip().splitlines()[0]).parse_args(argv)
    if args.run is not None:
        raise SystemExit("failure_force_vs_height.py runs its own grid (a study); --run is not used")
    base = run_config(args.quick)
    grid = study_grid(args.quick)
    heights, seeds = grid["scene.fill_height"], grid["seed"]
    folder = study_folder(args)
    extras = [] if args.quick else extra_studies(base, seeds)

    # %%
    # The grid and the studies beside it: one run per point, made (or resumed) by
    # granfail.study.sweeps and reused next time; all points go through one pool of two workers
    # (every point checked first), the longest (the 3 mm beads) first so that both end together.
    studies = ([(tag, cfg, g) for tag, _, cfg, g in extras if tag == "3mm"] + [(None, base, grid)]
               + [(tag, cfg, g) for tag, _, cfg, g in extras if tag != "3mm"])
    progress = {tag: sweep_progress(tag or "grid", len(study.grid_points(g))) for tag, _, g in studies}
    tables = dict(zip((tag for tag, _, _ in studies),
                      study.sweeps(studies, folder, backend=args.backend, plot=False, max_workers=2,
                                   on_result=lambda tag, row: progress[tag](row))))
    rows = tables[None]
    extra = [dict(r, variant=variant) for tag, variant, _, _ in extras for r in tables[tag]]
    if extras:
        # The reference case itself (Table 1 friction, 5 mm beads), from the grid, to compare with.
        ref = base["scene"]
        extra += [dict(r, variant=REFERENCE) for r in rows
                  if r["scene.column_diameter"] == ref["column_diameter"]
                  and r["scene.fill_height"] == ref["fill_height"] and r["scene.friction"] == "table1"]

    # %%
    colours = {1.49: "C0", 1.75: "C1"}
    markers = {"table1": "o", "low": "s"}
    fig, axes = plt.subplots(1, 2 if extra else 1, figsize=(10 if extra else 6, 4.2), constrained_layout=True,
                             squeeze=False)
    ax = axes[0, 0]
    inset = ax.inset_axes([0.07, 0.6, 0.3, 0.36])
    for dc in (1.49, 1.75):
        for fr in ("table1", "low"):
            pts = sorted({r["scene.fill_height"] for r in rows if r["scene.column_diameter"] == dc})
            vals = [[float(r["F_pf_escape"]) for r in rows if r["scene.column_diameter"] == dc
                     and r["scene.fill_height"] == h and r["scene.friction"] == fr and r["F_pf_escape"] is not None]
                    for h in pts]
            h = np.array([p for p, v in zip(pts, vals) if v])
            m = np.array([np.mean(v) for v in vals if v])
            lo = m - np.array([min(v) for v in vals if v])
            hi = np.array([max(v) for v in vals if v]) - m
            for a in (ax, inset):
                a.errorbar(h, m, yerr=[lo, hi], color=colours[dc], marker=markers[fr], ms=4, capsize=2,
                           ls="-" if fr == "table1" else "--",
                           label=f"D_c = {dc} D_i, {'Table 1' if fr == 'table1' else 'lower'} friction")
    shallow = (min(heights) - 0.3, min(max(heights), 2.5))
    hh = np.linspace(*shallow, 50)
    for dc in (1.49, 1.75):
        inset.plot(hh, dc ** 2 * hh - 2.0 / 3.0, color=colours[dc], lw=0.8, ls=":")
    inset.set_xlim(*shallow)
    shown = [float(r["F_pf_escape"]) for r in rows
             if r["F_pf_escape"] is not None and r["scene.fill_height"] <= shallow[1]]
    inset.set_ylim(0.0, 1.15 * max(shown + [dc ** 2 * shallow[1] - 2.0 / 3.0 for dc in (1.49, 1.75)]))
    inset.set_title("shallow beds; dotted: hydrostatic", fontsize=7)
    inset.tick_params(labelsize=6)
    ax.set_yscale("log")
    # plain numbers at a few decades' marks (the data span about one decade)
    low_f, high_f = ax.get_ylim()
    ax.set_yticks([t for t in (1, 2, 3, 5, 10, 20, 30, 50, 100) if low_f <= t <= high_f])
    ax.yaxis.set_major_formatter(ScalarFormatter())
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("H / D_i")
    ax.set_ylabel("F_pf at escape / F_0")
    ax.legend(fontsize=7, loc="lower right")
    if extra:
        ax2 = axes[0, 1]
        names = [REFERENCE] + [e[1] for e in extras]
        for k, name in enumerate(names):
            v = [float(r["F_pf_escape"]) for r in extra if r["variant"] == name and r["F_pf_escape"] is not None]
            if not v:
                continue
            if name == REFERENCE:  # the reference's mean and spread across the panel, to compare with
                ax2.axhline(np.mean(v), color="0.5", lw=0.8, ls=":")
                ax2.axhspan(min(v), max(v), color="0.9", zorder=0)
            ax2.errorbar([k], [np.mean(v)], yerr=[[np.mean(v) - min(v)], [max(v) - np.mean(v)]], fmt="o",
                         color=colours[1.49], capsize=3)
            ax2.plot([k + 0.12] * len(v), v, ".", color=colours[1.49], alpha=0.5, ms=4)  # the fills
        ax2.set_xticks(range(len(names)), names, fontsize=8)
        ax2.set_xlim(-0.5, len(names) - 0.5)
        ax2.set_ylabel("F_pf at escape / F_0")
        ax2.set_title(f"D_c = {base['scene']['column_diameter']} D_i, H = {base['scene']['fill_height']} D_i",
                      fontsize=9)
    fig.suptitle(f"mean over {len(seeds)} fills per point, bars: min-max"
                 + ("; right: the reference's spread in grey, each fill a dot" if extra else ""), fontsize=9)
    return save(fig, args, "failure_force_vs_height")


if __name__ == "__main__":
    main()
