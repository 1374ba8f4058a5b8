"""The gallery: every study script runs with --quick (Agg backend) and writes its figure."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import granfail

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: The gallery scripts (sphinx-gallery format, ``--quick --out DIR``) and what each writes.
GALLERY = {
    "road_to_failure.py": ["road_to_failure.png"],
    "contact_statistics.py": ["contact_statistics.png"],
    "force_maps.py": ["force_maps.png"],
    "persistence_diagrams.py": ["persistence_diagrams.png", "persistence_diagrams.gif"],
    "structure_sizes.py": ["structure_sizes.png"],
    "persistence_by_strength.py": ["persistence_by_strength.png"],
    "generators_by_strength.py": ["generators_by_strength.png"],
    "slab_measures.py": ["slab_measures.png"],
    "speed_accuracy.py": ["speed_accuracy.png"],
    "wall_support.py": ["wall_support.png"],
    "backends_side_by_side.py": ["backends_side_by_side.png"],
    "bring_your_own_data.py": ["bring_your_own_data.png"],
    "failure_force_vs_height.py": ["failure_force_vs_height.png"],
}
#: Scripts that need the LIGGGHTS program when no data files are given.
NEEDS_LIGGGHTS = {"bring_your_own_data.py"}


def test_every_gallery_script_is_listed():
    scripts = {p.name for p in EXAMPLES.glob("*.py") if not p.name.startswith("_")}
    older = {"pullout_demo.py", "rate_on_one_packing.py", "seed_spread.py"}  # plain scripts, no --quick
    assert scripts - older == set(GALLERY)


@pytest.fixture(scope="module")
def gallery_out(tmp_path_factory):
    # one folder for all: the scripts share the quick run they make on first use
    return tmp_path_factory.mktemp("gallery")


@pytest.mark.skipif("numba" not in granfail.available_backends(), reason="needs the numba backend")
@pytest.mark.parametrize("script", sorted(GALLERY))
def test_gallery_script_runs_quick(script, gallery_out):
    if script in NEEDS_LIGGGHTS and shutil.which("liggghts") is None:
        pytest.skip("needs the liggghts program to make its example data")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), "--quick", "--out", str(gallery_out)],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in GALLERY[script]:
        out = gallery_out / name
        assert out.is_file() and out.stat().st_size > 1000, name
        assert str(out) in proc.stdout


def test_every_point_of_the_full_failure_force_study_passes_the_checks_of_a_run(monkeypatch):
    # The full study runs for a day and its --quick test does not reach the extras beside the
    # grid: every point it would run must pass the checks a run makes first (a time step too
    # long for the 3 mm beads once stopped it after the grid's 60 runs).
    import importlib

    from granfail import study

    monkeypatch.syspath_prepend(str(EXAMPLES))
    script = importlib.import_module("failure_force_vs_height")
    gallery = importlib.import_module("_gallery")
    base, grid = gallery.run_config(False), gallery.study_grid(False)
    extras = script.extra_studies(base, grid["seed"])
    assert [e[0] for e in extras] == ["mu_intruder_bead", "mu_bead_bead", "mu_bead_side", "3mm"]
    assert len(study.check_grid(base, grid)) == 60
    for tag, _, cfg, g in extras:
        assert len(study.check_grid(cfg, g)) == len(grid["seed"]), tag
    small = extras[-1][2]["simulation"]
    assert (small["dt"], small["pull_dt"]) == (0.6 * base["simulation"]["dt"], 0.6 * base["simulation"]["pull_dt"])


def test_docstring_is_a_gallery_header():
    for script in GALLERY:
        text = (EXAMPLES / script).read_text()
        assert text.startswith('"""\n'), script
        title, underline = text.split("\n")[1:3]
        assert underline == "=" * len(title), script
        assert "# %%" in text, script
