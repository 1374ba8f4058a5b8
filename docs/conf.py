"""Sphinx configuration of granfail's documentation site (API, guides, gallery).

Build: ``python -m sphinx -b html docs docs/_build/html`` (runs the gallery's scripts with
``--quick``); add ``-D plot_gallery=0`` to build without running them.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "src"))

project = "granfail"
author = "the granfail developers"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.autosummary", "myst_parser",
              "sphinx_gallery.gen_gallery"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "gallery/*.ipynb", "gallery/*.py.md5"]
napoleon_numpy_docstring = True
napoleon_google_docstring = False
autodoc_member_order = "bysource"
autodoc_typehints = "description"
myst_heading_anchors = 3
html_theme = "alabaster"
suppress_warnings = ["myst.xref_missing", "myst.header"]


def _quick_argv(script_file, gallery_conf):
    """Every gallery script runs on its tiny inputs when the site is built."""
    return ["--quick", "--out", str(Path(gallery_conf["src_dir"]) / "_build" / "gallery-runs")]


sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "gallery",
    "filename_pattern": r".*\.py",
    # helpers of the scripts, and the older plain scripts without a gallery header
    "ignore_pattern": r"(_gallery|_by_range|pullout_demo|rate_on_one_packing|seed_spread)\.py",
    "reset_argv": _quick_argv,
    "download_all_examples": False,
    "image_scrapers": ("matplotlib",),
}
