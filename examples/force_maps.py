"""
Force maps just before failure
==============================

Angle-averaged maps in the (r, z) plane of the inter-particle contact forces (SPEC section 5):
the normal and the tangential force, each split into its radial and vertical component, averaged
over the contacts whose contact point falls in a cell (bead-bead contacts only; magnitudes; in
``F_0``), from the last snapshot before first motion. The intruder's outline is drawn in black;
grey cells hold no contact.

    python examples/force_maps.py [--quick] [--backend numba|liggghts] [--out DIR]
"""

# %%
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402

from _gallery import ensure_run, parser, plt, save  # noqa: E402
from granfail.measures import force_maps  # noqa: E402
from granfail.measures.maps import default_edges  # noqa: E402
from granfail.plots import run_scales  # noqa: E402


def main(argv=None):
    args = parser(__doc__.strip().splitlines()[0]).parse_args(argv)
    rf = ensure_run(args)
    sc = run_scales(rf)
    g = rf.geometry
    di = g["intruder_diameter"]

    # %%
    # The snapshot: the last one of the pull before first motion ("just before failure").
    info = rf.snapshot_info()
    t_fail = rf.events["first_motion"]["time"] if "first_motion" in rf.events else np.inf
    before = [k for k, i in enumerate(info) if i.get("phase") in ("relaxed", "pull") and i["time"] <= t_fail]
    k = before[-1]
    snap = rf.snapshot(k)
    edges = default_edges(0.5 * g["column_diameter"], max(rf.events["packing"]["bed_height"], g["fill_height"]), di, 0.1)
    maps = force_maps(snap, *edges, di)

    # %%
    # Four panels, one colour scale per row (normal, tangential), a perceptually uniform map.
    parts = [("normal_r", "normal, radial"), ("normal_z", "normal, vertical"),
             ("tangential_r", "tangential, radial"), ("tangential_z", "tangential, vertical")]
    aspect = maps.r_edges[-1] / maps.z_edges[-1]  # panels as wide as the column is, relative to its height
    fig, axes = plt.subplots(2, 2, figsize=(2 * (3.6 * aspect + 0.9) + 1.6, 8), sharex=True, sharey=True,
                             constrained_layout=True)
    z0 = rf.events["pull_start"]["z0"] / di
    for row, pair in enumerate((parts[:2], parts[2:])):
        values = [sc.to_force(np.asarray(getattr(maps, key))) for key, _ in pair]
        vmax = np.nanmax([np.nanmax(v) for v in values])
        for col, ((key, title), v) in enumerate(zip(pair, values)):
            ax = axes[row, col]
            im = ax.pcolormesh(maps.r_edges, maps.z_edges, v.T, shading="flat", cmap="viridis", vmin=0.0, vmax=vmax)
            a = np.linspace(0, np.pi, 50)
            ax.plot(0.5 * np.sin(a), z0 + 0.5 * np.cos(a), color="k", lw=1.0)
            ax.set_facecolor("0.9")  # cells without contacts
            ax.set_title(title, fontsize=9)
            ax.set_aspect("equal")
        fig.colorbar(im, ax=axes[row, :], label="mean force magnitude / F_0", shrink=0.8)
    for ax in axes[1]:
        ax.set_xlabel("r / D_i")
    for ax in axes[:, 0]:
        ax.set_ylabel("z / D_i")
    fig.suptitle(f"F_p = {sc.to_force(info[k]['F_p']):.3g} F_0 (last snapshot before first motion)", fontsize=10)
    return save(fig, args, "force_maps")


if __name__ == "__main__":
    main()
