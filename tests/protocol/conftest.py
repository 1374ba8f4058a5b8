"""A small softened column that runs the whole protocol in a few seconds."""

from __future__ import annotations

import pytest

import granfail
from granfail import config

#: ~250 beads of 8 mm in a 1.75 D_i column filled to 1.5 D_i; moduli / 1000, fast pull.
SMALL = {
    "seed": 1,
    "scene": {"column_diameter": 1.75, "fill_height": 1.5, "bead_diameter": 0.008, "youngs_scale": 1e-3},
    "simulation": {"dt": 2.5e-5, "threads": 1},
    "fill": {"mass_flow_rate": 1.0},
    "relax": {"ke_threshold": 1e-5, "max_time": 1.0},
    "pull": {"rate": 20.0},
    "output": {"sample_interval": 0.05, "snapshot_every_force": 2.0, "map_forces": [0.0, 1.0],
               "checkpoint_wall_s": 1000.0},
}


def small_config(**overrides) -> dict:
    """The small column's config with dotted-key overrides."""
    return config.merge(config.merge(config.defaults(), SMALL), config.nest(overrides))


needs_numba = pytest.mark.skipif("numba" not in granfail.available_backends(),
                                 reason="the numba backend is not installed")


@pytest.fixture(scope="session")
def small_run(tmp_path_factory):
    """One complete run of the small column: (summary, run file path, config)."""
    if "numba" not in granfail.available_backends():
        pytest.skip("the numba backend is not installed")
    from granfail import protocol

    out = tmp_path_factory.mktemp("small_run")
    cfg = small_config()
    summary = protocol.run(cfg, out, progress=False)
    return summary, out / protocol.RUN_FILE, cfg
