import pytest

from granfail import config
from granfail.errors import ConfigError


def test_presets_build_and_differ():
    demo = config.build(preset="demo")
    ref = config.build(preset="reference")
    assert demo["scene"]["youngs_scale"] == 3e-3 and ref["scene"]["youngs_scale"] == 1.0
    assert ref["simulation"]["dt"] == 5e-7 and ref["pull"]["rate"] == 1.0
    assert demo["scene"]["fill_height"] == pytest.approx(4.18) and demo["scene"]["column_diameter"] == 1.49


def test_overrides_are_typed(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[pull]\nrate = 3.0\n[scene]\nfill_height = 2.5\n")
    cfg = config.build(path=p, preset="demo", overrides=["pull.rate=7", "scene.friction=low", "seed=4",
                                                          "output.map_forces=[1.0, 2.0]"])
    assert cfg["pull"]["rate"] == 7 and cfg["scene"]["fill_height"] == 2.5
    assert cfg["scene"]["friction"] == "low" and cfg["seed"] == 4 and cfg["output"]["map_forces"] == [1.0, 2.0]
    # A config written back as TOML reads back the same.
    assert config.validate(__import__("tomllib").loads(config.to_toml(cfg))) == cfg


@pytest.mark.parametrize("override, message", [
    ("scene.heigth=3", "unknown config key 'scene.heigth'"),
    ("nosuch.key=1", "unknown config key 'nosuch.key'"),
    ("scene.fill_height=-1", "scene.fill_height = -1 must be > 0"),
    ("scene.column_diameter=0.8", "column_diameter = 0.8 D_i is not wider than the intruder"),
    ("fill.n_beads=50000", "fill.n_beads = 50000 beads do not fit"),
    ("pull.rate=fast", "pull.rate = 'fast' must be"),
    ("scene.friction=sticky", "scene.friction = 'sticky'; allowed: 'table1', 'low'"),
    ("relax.trim=1", "relax.trim = 1 must be true or false"),
    ("pull.escape_rise=0.001", "escape cannot come before first motion"),
    ("simulation.dt=-1e-6", "simulation.dt = -1e-06 must be > 0 or 'auto'"),
])
def test_bad_values_name_key_and_value(override, message):
    with pytest.raises(ConfigError) as err:
        config.build(preset="demo", overrides=[override])
    assert message in str(err.value)


def test_unknown_key_in_file_and_bad_toml(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[fill]\nflow = 2\n")
    with pytest.raises(ConfigError, match=r"unknown config key 'fill.flow'"):
        config.build(path=p)
    p.write_text("[fill\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        config.build(path=p)
    with pytest.raises(ConfigError, match="does not exist"):
        config.build(path=tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="unknown preset 'fast'"):
        config.build(preset="fast")


def test_max_beads_bound():
    # 0.64 of the free volume over the bead volume.
    import math
    n = config.max_beads(0.05, 0.1, 0.005, 0.03)
    free = math.pi * 0.025 ** 2 * 0.1 - math.pi * 0.03 ** 3 / 6
    assert n == int(0.64 * free / (math.pi * 0.005 ** 3 / 6))
