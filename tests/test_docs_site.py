"""The documentation site builds (Sphinx + sphinx-gallery; the gallery's scripts are executed by
tests/test_examples.py, not here, to keep CI within its budget)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

pytest.importorskip("sphinx")
pytest.importorskip("sphinx_gallery")
pytest.importorskip("myst_parser")


def test_site_builds_with_api_guides_and_gallery(tmp_path):
    # a copy of docs/ and examples/, so that the build's generated files stay out of the tree
    for part in ("docs", "examples"):
        shutil.copytree(ROOT / part, tmp_path / part, ignore=shutil.ignore_patterns("_build", "gallery", "figures"))
    out = tmp_path / "html"
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-q", "-D", "plot_gallery=0",
                           str(tmp_path / "docs"), str(out)], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "ERROR" not in proc.stderr, proc.stderr[-3000:]
    for page in ("index.html", "api.html", "protocol.html", "engine.html", "run-file.html", "analysis.html",
                 "gallery/index.html"):
        assert (out / page).is_file(), page
    scripts = [p.stem for p in (ROOT / "examples").glob("*.py") if not p.name.startswith("_")
               and p.stem not in ("pullout_demo", "rate_on_one_packing", "seed_spread")]
    for stem in scripts:
        assert (out / "gallery" / f"{stem}.html").is_file(), stem
    api = (out / "api.html").read_text()
    assert "PulloutRun" in api and "analyse_run_file" in api and "export_vtk" in api
