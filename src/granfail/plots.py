"""Figures of a run: the road to failure (SPEC section 5 series against F_p) and force maps."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .runfile import RunFile
from .units import Scales

#: (series key, axis label) of the road-to-failure panels; forces in F_0, heights in D_i.
PANELS = (("z_intruder", "rise / D_i"), ("F_w", "F_w / F_0"), ("F_n_a", "F_n,a / F_0"), ("F_t_a", "F_t,a / F_0"),
          ("Ft_over_Fn", "<F_t/F_n>"), ("N_s", "N_s"), ("N_b", "N_b"), ("Ek_over_Ep", "E_k / E_p"))


def run_scales(rf: RunFile) -> Scales:
    """The SPEC section 4 scales of a run (needs its measured packing fraction)."""
    g = rf.geometry
    return Scales(g["intruder_diameter"], g["bead_density"], rf.events["packing"]["packing_fraction"], g["g"])


def plot_road_to_failure(run_file: str | Path, path: str | Path) -> Path:
    """Eight panels of the pull's windowed series against ``F_p / F_0``, failure forces marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rf = RunFile(run_file)
    sc = run_scales(rf)
    raw = rf.series
    w = rf.windowed()
    pull = raw["phase"] == 3
    fp = sc.to_force(raw["F_p"][pull])
    z0 = rf.events["pull_start"]["z0"]
    fig, axes = plt.subplots(4, 2, figsize=(8, 9), sharex=True)
    for ax, (key, label) in zip(axes.flat, PANELS):
        y = w[key][pull] if key in w else raw[key][pull]
        if key == "z_intruder":
            y = sc.to_length(y - z0)
        elif key in ("F_w", "F_n_a", "F_t_a"):
            y = sc.to_force(y)
        ax.plot(fp, y, lw=1)
        ax.set_ylabel(label)
        for ev, style in (("first_motion", ":"), ("escape", "--")):
            if ev in rf.events:
                ax.axvline(sc.to_force(rf.events[ev]["F_p"]), color="k", ls=style, lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel("F_p / F_0")
    fig.suptitle(f"{Path(run_file).parent.name}: dotted first motion, dashed escape", fontsize=9)
    return _save(fig, path)


def plot_force_map(run_file: str | Path, path: str | Path, index: int = -1, component: str = "normal_z") -> Path:
    """One stored (r, z) force map (component in F_0) as an image."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rf = RunFile(run_file)
    maps = rf.maps()
    if not maps:
        raise ValueError(f"{str(run_file)!r} holds no force maps (set output.map_forces)")
    m = maps[index]
    sc = run_scales(rf)
    fig, ax = plt.subplots(figsize=(3.5, 6))
    im = ax.pcolormesh(m["r_edges"], m["z_edges"], sc.to_force(np.asarray(m[component])).T, shading="flat")
    fig.colorbar(im, ax=ax, label=f"{component} / F_0")
    ax.set_xlabel("r / D_i")
    ax.set_ylabel("z / D_i")
    ax.set_title(f"F_p = {sc.to_force(m['F_p']):.3g} F_0", fontsize=9)
    return _save(fig, path)


def _save(fig, path: str | Path) -> Path:
    """Lay out, write as PNG (120 dpi) and close a figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
