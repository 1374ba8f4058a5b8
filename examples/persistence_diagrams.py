"""
Persistence diagrams on the road to failure
===========================================

The beta_0 (clusters) and beta_1 (loops) persistence diagrams of the force network (SPEC
section 6: superlevel filtration of the normal contact forces, divided by the snapshot's mean
normal force) at three pull forces, and an animation of both diagrams as ``F_p`` rises (GIF
through matplotlib's Pillow writer; also MP4 when ffmpeg is installed). Points far from the
diagonal are strong, long-lived structures; essential classes (never dying) sit at death 0.

    python examples/persistence_diagrams.py [--quick] [--backend numba|liggghts] [--out DIR]
"""

# %%
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402

from _gallery import ensure_run, parser, plt, save  # noqa: E402
from granfail import ph  # noqa: E402
from granfail.network import ContactNetwork  # noqa: E402
from granfail.plots import run_scales  # noqa: E402


def _draw(axes, dgms, fp_f0, tops):
    for ax, d, top, title in zip(axes, dgms, tops, ("beta_0 (clusters)", "beta_1 (loops)")):
        ax.clear()
        fin = ~d.essential
        ax.scatter(d.deaths[fin], d.births[fin], s=8, color="C0", alpha=0.7, label="finite")
        ax.scatter(d.deaths[~fin], d.births[~fin], s=30, facecolors="none", edgecolors="C3", label="essential")
        ax.plot([0, top], [0, top], color="0.5", lw=0.8)
        ax.set_xlim(-0.05 * top, top)
        ax.set_ylim(0, top)
        ax.set_xlabel("death D (units of F_n,a)")
        ax.set_ylabel("birth B (units of F_n,a)")
        ax.set_title(f"{title}, F_p = {fp_f0:.2g} F_0", fontsize=9)
    axes[0].legend(fontsize=7, loc="lower right")


def main(argv=None):
    args = parser(__doc__.strip().splitlines()[0]).parse_args(argv)
    rf = ensure_run(args)
    sc = run_scales(rf)
    info = [(k, i) for k, i in enumerate(rf.snapshot_info()) if i.get("phase") == "pull"]
    escape = rf.events.get("escape", {}).get("time", np.inf)
    info = [(k, i) for k, i in info if i["time"] <= escape]

    # %%
    # Diagrams of every pull snapshot before escape (superlevel filtration, normalised forces).
    dgms = [ph.diagrams(ContactNetwork.from_snapshot(rf.snapshot(k)), maxdim=1) for k, _ in info]
    fps = [sc.to_force(i["F_p"]) for _, i in info]
    # one scale per dimension, kept over all snapshots (so the animation does not jump)
    tops = [1.05 * max(float(np.max(pair[dim].births, initial=1.0)) for pair in dgms) for dim in (0, 1)]

    # %%
    # Three pull forces: the first snapshot, the middle one and the last before escape.
    chosen = sorted({0, len(dgms) // 2, len(dgms) - 1})
    fig, axes = plt.subplots(len(chosen), 2, figsize=(7, 3.2 * len(chosen)), constrained_layout=True, squeeze=False)
    for row, c in enumerate(chosen):
        _draw(axes[row], dgms[c], fps[c], tops)
    save(fig, args, "persistence_diagrams")
    plt.close(fig)

    # %%
    # The animation, one frame per snapshot.
    fig, axes = plt.subplots(1, 2, figsize=(7, 3.4), constrained_layout=True)
    anim = animation.FuncAnimation(fig, lambda n: _draw(axes, dgms[n], fps[n], tops), frames=len(dgms))
    gif = args.out / "persistence_diagrams.gif"
    anim.save(gif, writer=animation.PillowWriter(fps=4))
    print(gif)
    if shutil.which("ffmpeg"):
        mp4 = args.out / "persistence_diagrams.mp4"
        anim.save(mp4, writer=animation.FFMpegWriter(fps=4))
        print(mp4)
    plt.close(fig)
    return gif


if __name__ == "__main__":
    main()
