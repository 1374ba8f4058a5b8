"""Numbers in the docs come from the scripts that measure them, not from typing."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
import demo_record  # noqa: E402


def test_demo_figures_in_the_docs_are_the_recorded_run():
    if not demo_record.RESULT.exists():
        pytest.fail("benchmarks/results/demo.json is missing: run python benchmarks/demo_record.py")
    rec = json.loads(demo_record.RESULT.read_text())
    text = demo_record.figures_text(rec)
    for doc in demo_record.DOCS:
        body = doc.read_text()
        assert f"{demo_record.BEGIN}{text}{demo_record.END}" in body, f"{doc.name}: rerun benchmarks/demo_record.py"


def test_the_block_is_replaced_and_nothing_else():
    old = f"a {demo_record.BEGIN}old\nstuff{demo_record.END} b"
    assert demo_record.replace_block(old, "new") == f"a {demo_record.BEGIN}new{demo_record.END} b"
    with pytest.raises(ValueError, match="no"):
        demo_record.replace_block("no markers", "x")


def test_preset_notes_in_the_protocol_docs_are_the_measured_ones():
    # benchmarks/fidelity.py --write-presets writes preset_fidelity.json and this block together
    from granfail import config

    body = (ROOT / "docs" / "protocol.md").read_text()
    block = f"{config.PRESET_NOTES_BEGIN}{config.preset_notes_markdown()}{config.PRESET_NOTES_END}"
    assert block in body, "docs/protocol.md: rerun python benchmarks/fidelity.py --report --write-presets"
    for name in config.PRESETS:
        assert all(line in body for line in config.preset_notes(name))
