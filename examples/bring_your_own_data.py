"""
Bring your own data: the analysis of a DEM run made elsewhere
=============================================================

The force network and its persistent homology from the dump files of a run made outside
granfail: an atom ``dump custom`` (``id type x y z radius ...``) and a ``dump local`` of
``compute pair/gran/local`` (LIGGGHTS or LAMMPS). Give your own files with ``--atoms`` and
``--pairs`` (and ``--keywords``, the keywords your compute was given); without them the script
makes a small LIGGGHTS run when the ``liggghts`` program is installed and reads its dumps. The
figure: the distribution of the normal contact forces and the beta_0 / beta_1 diagrams.

    python examples/bring_your_own_data.py [--quick] [--atoms A --pairs P] [--out DIR]
"""

# %%
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402

from _gallery import parser, plt, save  # noqa: E402
from granfail import Simulator, ph, scenes  # noqa: E402
from granfail.dump_snapshot import DEFAULT_PAIR_KEYWORDS  # noqa: E402
from granfail.network import ContactNetwork  # noqa: E402


def make_dumps(out: Path, quick: bool) -> tuple[Path, Path]:
    """A LIGGGHTS run of a softened column, left with its dump files (the data 'from elsewhere')."""
    work = out / "runs" / "liggghts-dumps"
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    scene, geo = scenes.pullout_column(fill_height=1.2 if quick else 2.0, youngs_scale=1e-3)
    scene = scene.with_bodies(scenes.lattice_beads(scene, geo, (1.0 if quick else 1.8) * geo.intruder_diameter, seed=3))
    with Simulator.create("liggghts", scene, dt=2e-5, stability="warn",
                          backend_options={"config": {"workdir": str(work), "keep_workdir": True}}) as sim:
        sim.step(15000 if quick else 30000)
        sim.snapshot()  # writes the atom and contact dumps of this step
        step, folder = sim.step_count, sim.workdir
    return folder / f"snap_atoms.{step}", folder / f"snap_pairs.{step}"


def main(argv=None):
    p = parser(__doc__.strip().splitlines()[0])
    p.add_argument("--atoms", type=Path, help="your atom dump (dump custom)")
    p.add_argument("--pairs", type=Path, help="your contact dump (dump local of compute pair/gran/local)")
    p.add_argument("--keywords", nargs="+", default=list(DEFAULT_PAIR_KEYWORDS),
                   help="the keywords your pair/gran/local compute was given")
    args = p.parse_args(argv)
    if args.atoms is None or args.pairs is None:
        if shutil.which("liggghts") is None:
            raise SystemExit("give --atoms and --pairs (no 'liggghts' program here to make an example run)")
        args.atoms, args.pairs = make_dumps(args.out, args.quick)

    # %%
    # The network: beads and the intruder (the largest atom) as nodes, contacts as edges weighed
    # by the normal force over the mean; then its diagrams.
    net = ContactNetwork.from_dump(args.atoms, args.pairs, pair_keywords=args.keywords)
    dgms = ph.diagrams(net, maxdim=1)
    print(f"{net.n_nodes} bodies, {net.n_edges} contacts; beta_0 {dgms[0].count()} points, "
          f"beta_1 {dgms[1].count()} points")

    # %%
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), constrained_layout=True)
    w = np.asarray(net.weights)
    axes[0].hist(w, bins=np.linspace(0, max(5.0, w.max()), 40), density=True, color="C0")
    axes[0].set_yscale("log")
    axes[0].set_xlabel("normal force / mean (dimensionless)")
    axes[0].set_ylabel("probability density")
    for ax, d, title in zip(axes[1:], dgms, ("beta_0 (clusters)", "beta_1 (loops)")):
        fin = ~d.essential
        ax.scatter(d.deaths[fin], d.births[fin], s=8, color="C0", label="finite")
        ax.scatter(d.deaths[~fin], d.births[~fin], s=24, facecolors="none", edgecolors="C3", label="essential")
        top = 1.05 * float(np.max(d.births, initial=1.0))
        ax.plot([0, top], [0, top], color="0.5", lw=0.8)
        ax.set_xlabel("death D (units of F_n,a)")
        ax.set_ylabel("birth B (units of F_n,a)")
        ax.set_title(title, fontsize=9)
    axes[1].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"from {args.atoms.name} and {args.pairs.name}", fontsize=9)
    return save(fig, args, "bring_your_own_data")


if __name__ == "__main__":
    main()
