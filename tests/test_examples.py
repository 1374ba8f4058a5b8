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


def test_docstring_is_a_gallery_header():
    for script in GALLERY:
        text = (EXAMPLES / script).read_text()
        assert text.startswith('"""\n'), script
        title, underline = text.split("\n")[1:3]
        assert underline == "=" * len(title), script
        assert "# %%" in text, script
