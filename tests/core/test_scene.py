"""Scene model: validation on construction, TOML round trip, the pull-out factory."""

from __future__ import annotations

import numpy as np
import pytest

from granfail import (ConfigError, CylinderWall, ExternalForce, Material, PairProperties, PlaneWall,
                      Scene, Sphere, scenes)
from granfail import physics as P


def _mats():
    return [Material("glass", 1e10, 0.2, 2500.0), Material("steel", 2e11, 0.3, 7800.0)]


def _pairs():
    return {("glass", "glass"): PairProperties(0.4, 0.9), ("glass", "steel"): PairProperties(0.45, 0.8),
            ("steel", "steel"): PairProperties(0.45, 0.8)}


def test_missing_pair_is_named():
    with pytest.raises(ConfigError, match=r"pair \(glass, steel\) is needed"):
        Scene(materials=_mats(), pairs={("glass", "glass"): PairProperties(0.4, 0.9)},
              bodies=[Sphere((0, 0, 0.01), 0.0025, "glass")], walls=[PlaneWall("floor", "steel")])


@pytest.mark.parametrize("kwargs, message", [
    (dict(youngs_modulus=-1.0), "youngs_modulus = -1.0 must be > 0.0"),
    (dict(poisson_ratio=0.5), "poisson_ratio = 0.5 must be < 0.5"),
    (dict(density=float("nan")), "density must be finite"),
    (dict(name="bad name"), "not a valid name"),
    (dict(name="x\nshell rm"), "not a valid name"),
])
def test_material_validation(kwargs, message):
    args = dict(name="glass", youngs_modulus=1e10, poisson_ratio=0.2, density=2500.0)
    args.update(kwargs)
    with pytest.raises(ConfigError, match=message):
        Material(**args)


def test_pair_validation():
    with pytest.raises(ConfigError, match="restitution = 1.5 must be <= 1.0"):
        PairProperties(0.3, 1.5)
    with pytest.raises(ConfigError, match="friction = -0.1 must be >= 0.0"):
        PairProperties(-0.1, 0.5)


def test_unknown_material_and_body_name_errors():
    with pytest.raises(ConfigError, match="material 'rubber' is not defined"):
        Scene(materials=_mats(), pairs=_pairs(), bodies=[Sphere((0, 0, 0), 0.001, "rubber")])
    with pytest.raises(ConfigError, match="no body has that name"):
        Scene(materials=_mats(), pairs=_pairs(), bodies=[Sphere((0, 0, 0), 0.001, "glass")],
              external_forces=[ExternalForce("ghost")])


def test_body_outside_cylinder():
    with pytest.raises(ConfigError, match="outside wall 'side'"):
        Scene(materials=_mats(), pairs=_pairs(), bodies=[Sphere((0.2, 0, 0.01), 0.001, "glass")],
              walls=[CylinderWall("side", "steel", 0.05)])


def test_toml_round_trip(tmp_path):
    scene, geom = scenes.pullout_column()
    scene = scene.with_bodies(scenes.lattice_beads(scene, geom, 0.06, seed=2, velocity_scale=0.01))
    path = tmp_path / "scene.toml"
    scene.to_toml(path)
    again = Scene.from_toml(path)
    assert again.n_bodies == scene.n_bodies
    np.testing.assert_array_equal(again.bodies.positions, scene.bodies.positions)
    np.testing.assert_array_equal(again.bodies.velocities, scene.bodies.velocities)
    assert again.bodies.names == {"intruder": 0}
    assert again.pairs == scene.pairs
    assert [w.name for w in again.walls] == ["floor", "side"]


def test_toml_unknown_key_is_named(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[[materials]]\nname = "glass"\nyoungs_modulus = 1e10\npoisson_ratio = 0.2\n'
                    'density = 2500\ncolour = "green"\n')
    with pytest.raises(ConfigError, match="materials\\[0\\]: unknown key 'colour'"):
        Scene.from_toml(path)
    path.write_text('gravty = [0, 0, -9.81]\n')
    with pytest.raises(ConfigError, match="unknown key 'gravty'"):
        Scene.from_toml(path)
    with pytest.raises(ConfigError, match="does not exist"):
        Scene.from_toml(tmp_path / "missing.toml")


def test_pullout_column_defaults():
    scene, geom = scenes.pullout_column()
    di = scenes.INTRUDER_DIAMETER
    assert geom.column_diameter == pytest.approx(1.49 * di)
    assert geom.fill_height == pytest.approx(4.18 * di)
    assert scene.body_mass("intruder") == pytest.approx(0.172, rel=0.005)
    assert scene.pair("glass", "pvc").friction == 0.30
    assert scene.pair("glass", "intruder").restitution == 0.8
    low, _ = scenes.pullout_column(friction="low")
    assert low.pair("glass", "glass").friction == 0.35
    alone, _ = scenes.pullout_column(friction={"bead_side": 0.25})
    assert alone.pair("glass", "pvc").friction == 0.25 and alone.pair("glass", "glass").friction == 0.40
    si, g2 = scenes.pullout_column(column_diameter=0.06, fill_height=0.1, units="m")
    assert g2.column_diameter == 0.06


@pytest.mark.parametrize("kwargs, message", [
    (dict(column_diameter=0.9), "not wider than the intruder"),
    (dict(column_diameter=1.1), "narrower than one bead"),
    (dict(fill_height=-1.0), "fill_height = -1.0 must be > 0.0"),
    (dict(fill_height=0.5), "does not cover the intruder"),
    (dict(friction="high"), "friction set 'high'"),
    (dict(units="cm"), "units = 'cm'"),
])
def test_pullout_column_bad_input(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        scenes.pullout_column(**kwargs)


def test_physics_formulas():
    assert P.damping_beta(1.0) == 0.0
    assert P.damping_beta(0.0) == -1.0
    assert -1.0 < P.damping_beta(1e-300) < -0.99
    with pytest.raises(ValueError, match="outside"):
        P.damping_beta(1.2)
    # classic Hertz contact time constant 2.868 (m*^2 / (R* Y*^2 v))^(1/5)
    y, r, m, v = 5e9, 1e-3, 1e-5, 0.7
    assert P.hertz_contact_time(y, r, m, v) == pytest.approx(2.868 * (m * m / (r * y * y * v)) ** 0.2, rel=1e-3)
    assert P.rayleigh_time_step(0.0025, 2500, 1e10, 0.2) == pytest.approx(6.69e-6, rel=1e-3)
