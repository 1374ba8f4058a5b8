"""The shared figure of the two birth-range scripts: one measure of the beta_0 and beta_1
diagrams, split by birth range (strong > 2.5, medium 1-2.5, weak < 1), against F_p."""

from __future__ import annotations

import numpy as np

from _gallery import BIRTH_RANGE_COLOURS, ensure_run, mark_failure, ph_table, plt, save
from granfail.plots import run_scales


def figure(args, column: str, ylabel: str, name: str, title: str):
    rf = ensure_run(args)
    sc = run_scales(rf)
    table = ph_table(rf)
    pull = np.isfinite(table["F_p"]) & (table["F_p"] > 0)
    fp = sc.to_force(table["F_p"][pull])
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8), sharex=True, constrained_layout=True)
    for ax, k in zip(axes, (0, 1)):
        for rng, colour in BIRTH_RANGE_COLOURS.items():
            y = table[f"{column}{k}_{rng}"][pull]
            ax.plot(fp, np.where(y > 0, y, np.nan), "-o", ms=3, color=colour, label=rng)
        total = table[f"{column}{k}"][pull]
        ax.plot(fp, total, color="0.3", lw=1.0, ls="--", label="all")
        ax.set_yscale("log")
        ax.set_xlabel("F_p / F_0")
        ax.set_ylabel(ylabel.format(k=k))
        ax.set_title(f"beta_{k}", fontsize=9)
        mark_failure(ax, rf, sc.to_force)
    axes[0].legend(fontsize=8, title="birth range", title_fontsize=8)
    fig.suptitle(title, fontsize=10)
    return save(fig, args, name)
