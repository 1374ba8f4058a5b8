"""LIGGGHTS backend parts that need no binary: rendering, script, dump parser, configuration."""

from __future__ import annotations

import os
import stat
from dataclasses import replace

import pytest

from granfail import BackendNotAvailableError, ConfigError, Material, PairProperties, PlaneWall, Scene, SimulatorOptions
from granfail.backends.liggghts import LiggghtsConfig, LiggghtsSimulator, render, script
from granfail.backends.liggghts.dumps import read_dump
from tests.backends.liggghts_helpers import materials, pairs, sphere_on_floor

# ------------------------------------------------------------------------------- injection


@pytest.mark.parametrize("value", ["1 & shell touch pwned", "1e9\nshell touch pwned", "nan", float("nan"),
                                   float("inf"), "${x}", None, True, [1.0]])
def test_numbers_that_are_not_finite_reals_are_refused(value):
    with pytest.raises(ConfigError, match="youngs"):
        render.num(value, "youngs_modulus")


@pytest.mark.parametrize("value", ["glass\nshell touch pwned", "glass & shell touch pwned", "a b", "1abc",
                                   "glass;x", "gl$ass", "glass#c", "", "x" * 65, 3])
def test_names_that_are_not_identifiers_are_refused(value):
    with pytest.raises(ConfigError, match="not a valid name"):
        render.name(value, "material name")


def test_numbers_render_exactly():
    for v in (0.1, 1e-300, -2.5e-7, 123456789.123456789, 5e-324):
        assert float(render.num(v, "v")) == v


def test_line_guard_refuses_characters_with_a_meaning_in_liggghts():
    for bad in ("run 1\nshell ls", "print ${x}", "run 1 # c", "run 1 & shell ls", "shell 'x'"):
        with pytest.raises(ConfigError, match="unsafe line"):
            render.line(bad)
    assert render.line("run", "10") == "run 10"


def test_script_refuses_a_tampered_material_name(tmp_path, monkeypatch):
    """A name that bypassed Scene validation still cannot reach the script."""
    scene = sphere_on_floor()
    evil = Material("glass", 1e8, 0.2, 2500.0)
    object.__setattr__(evil, "name", "glass\nshell touch pwned")
    wall = PlaneWall("floor", "steel")
    object.__setattr__(wall, "material", "steel & shell touch pwned")
    with pytest.raises((ConfigError, KeyError)):
        script.wall_fix(wall, {"steel & shell touch pwned": 2})
    evil_scene = scene.replace()
    evil_scene.materials["glass"] = evil
    object.__setattr__(evil, "youngs_modulus", "1 & shell touch pwned")
    with pytest.raises(ConfigError, match="youngs_modulus"):
        script.physics(evil_scene, 1e-6, 1e-4)
    monkeypatch.chdir(tmp_path)
    assert not (tmp_path / "pwned").exists()


def test_scene_level_injection_is_refused_before_any_script():
    with pytest.raises(ConfigError, match="not a valid name"):
        Material("glass\nshell touch pwned", 1e8, 0.2, 2500.0)
    with pytest.raises(ConfigError, match="must be a number"):
        Material("glass", "1 & shell touch pwned", 0.2, 2500.0)


@pytest.mark.parametrize("e", [0.0, 1e-3, 0.05])
def test_restitution_liggghts_refuses_is_a_clear_error(e):
    scene = Scene(materials=materials(), pairs=pairs(restitution=e),
                  bodies=sphere_on_floor().bodies, walls=[PlaneWall("floor", "steel")])
    with pytest.raises(ConfigError, match=rf"restitution {e!r} is not supported by LIGGGHTS 3.8, which requires "
                                          r"0.05 < restitution <= 1"):
        script.physics(scene, 1e-6, 1e-4)
    script.physics(scene.replace(pairs=pairs(restitution=0.0501)), 1e-6, 1e-4)


def test_oblique_plane_is_a_clear_error():
    with pytest.raises(ConfigError, match="not along x, y or z"):
        script.plane_axis(PlaneWall("slope", "steel", normal=(0.0, 0.6, 0.8)))


def test_material_types_follow_scene_order():
    scene = sphere_on_floor()
    assert script.material_types(scene) == {"glass": 1, "steel": 2}
    text = "\n".join(script.physics(scene, 1e-6, 5e-4))
    assert "youngsModulus peratomtype 100000000.0 2000000000.0" in text
    assert "coefficientFriction peratomtypepair 2 0.4 0.4 0.4 0.4" in text
    assert "zplane 0.0 store_force yes" in text


def test_materials_in_use_take_the_first_types():
    """LIGGGHTS needs type 1 in use by an atom or a wall; a scene listing an unused material first
    (here: glass beads on a steel floor, with an unused "rubber" listed before both) still runs."""
    scene = sphere_on_floor()
    rubber = Material("rubber", 1e7, 0.45, 1100.0)
    scene = scene.replace(materials=[rubber, *scene.materials.values()],
                          pairs={**scene.pairs, ("glass", "rubber"): PairProperties(0.9, 0.5)})
    assert script.material_types(scene) == {"glass": 1, "steel": 2, "rubber": 3}
    text = "\n".join(script.physics(scene, 1e-6, 5e-4))
    # the property tables follow the types, not the scene's order
    assert "youngsModulus peratomtype 100000000.0 2000000000.0 10000000.0" in text
    # (glass-rubber is 0.9; the steel-rubber pair is never in contact: a placeholder 0.0)
    assert "coefficientFriction peratomtypepair 3 0.4 0.4 0.9 0.4 0.4 0.0 0.9 0.0 0.0" in text


def test_external_force_ramp_formula_is_exact():
    from granfail import ExternalForce

    lines = script.external_force(ExternalForce("bead", (0.0, 0.0, 1.5), (0.0, 0.0, -2.0), 3e-6),
                                  atom_id=4, t0=0.0, step0=0, dt=1e-6, defined=False)
    assert lines[0] == "group gfb_bead id 4"
    assert lines[3] == ("variable gff_bead_z equal (1.5)+(-2.0)*(((0.0+(step-0)*1e-06)-(3e-06))"
                        "+abs(((0.0+(step-0)*1e-06)-(3e-06))))/2")
    assert lines[-1] == "fix gff_bead gfb_bead addforce v_gff_bead_x v_gff_bead_y v_gff_bead_z"
    again = script.external_force(ExternalForce("bead", (0.0, 0.0, 2.0)), atom_id=4, t0=0.0, step0=0, dt=1e-6,
                                  defined=True)
    assert [x.split()[:2] for x in again] == [["variable", f"gff_bead_{a}"] for a in "xyz"]


# ------------------------------------------------------------------------------ dump parser

_ATOMS = """ITEM: TIMESTEP
10
ITEM: NUMBER OF ATOMS
2
ITEM: BOX BOUNDS mm mm mm
-1 1
-1 1
-1 1
ITEM: ATOMS x id type radius
0.10000000000000001 2 1 0.0025
-0.5 1 1 0.0025
"""


def test_dump_columns_are_read_by_header_name(tmp_path):
    path = tmp_path / "a.atoms"
    path.write_text(_ATOMS + _ATOMS.replace("\n10\n", "\n20\n").replace("x id", "id x"))
    frames = read_dump(path)
    assert [f.step for f in frames] == [10, 20]
    assert frames[0].column("id").tolist() == [2, 1]
    assert frames[0].column("x").tolist() == [0.1, -0.5]
    # the second frame lists the same numbers under swapped names
    assert frames[1].column("x").tolist() == [2.0, 1.0]
    with pytest.raises(Exception, match="'vx' missing"):
        frames[0].column("vx")


def test_a_frame_cut_short_is_dropped_and_earlier_frames_kept(tmp_path):
    path = tmp_path / "a.atoms"
    cut = _ATOMS.replace("\n10\n", "\n20\n")
    path.write_text(_ATOMS + cut[: cut.index("-0.5") + 3])  # second frame cut inside a number
    frames = read_dump(path)
    assert [f.step for f in frames] == [10]
    path.write_text(_ATOMS + "ITEM: TIMESTEP\n30\nITEM: NUMBER OF ATOMS\n")
    assert [f.step for f in read_dump(path)] == [10]


# --------------------------------------------------------------------------- configuration


def test_missing_binary_is_a_clear_error(tmp_path):
    config = LiggghtsConfig(binary=str(tmp_path / "no-such-liggghts"))
    with pytest.raises(BackendNotAvailableError, match="no-such-liggghts.*does not exist"):
        LiggghtsSimulator(sphere_on_floor(), SimulatorOptions(dt=1e-6, stability="warn"), config=config)
    with pytest.raises(BackendNotAvailableError, match="'liggghts-missing' not found on PATH"):
        LiggghtsConfig(binary="liggghts-missing").command(1)


def test_mpi_command_line(tmp_path):
    fake = tmp_path / "liggghts"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(fake.stat().st_mode | stat.S_IXUSR)
    launcher = tmp_path / "mpirun"
    launcher.write_text("#!/bin/sh\n")
    launcher.chmod(launcher.stat().st_mode | stat.S_IXUSR)
    cmd = LiggghtsConfig(binary=str(fake), mpirun=str(launcher), mpi_args=("--bind-to", "none")).command(3)
    assert cmd[:5] == [str(launcher), "-np", "3", "--bind-to", "none"]
    assert (os.geteuid() == 0) == ("--allow-run-as-root" in cmd)
    assert cmd[-6:] == ["-oL", str(fake), "-echo", "screen", "-log", "log.liggghts"]
    assert LiggghtsConfig(binary=str(fake)).command(1)[-5] == str(fake)


def test_config_from_environment_and_validation():
    cfg = LiggghtsConfig.from_env({"GRANFAIL_LIGGGHTS": "/opt/lig", "GRANFAIL_LIGGGHTS_RANKS": "4",
                                   "GRANFAIL_LIGGGHTS_KEEP": "1"})
    assert (cfg.binary, cfg.ranks, cfg.keep_workdir) == ("/opt/lig", 4, True)
    with pytest.raises(ConfigError, match="GRANFAIL_LIGGGHTS_RANKS = 'two'"):
        LiggghtsConfig.from_env({"GRANFAIL_LIGGGHTS_RANKS": "two"})
    for bad in (dict(ranks=0), dict(timeout=-1.0), dict(dump_every=0), dict(binary="")):
        with pytest.raises(ConfigError):
            LiggghtsConfig(**bad)
    assert replace(cfg, ranks=2).ranks == 2
