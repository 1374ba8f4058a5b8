"""Contact-law options (``SimulatorOptions.tangential_cap``, ``limit_damping``): what they fix; the default is SPEC's.

The oblique impact of a sphere on a plane in gross sliding (v_n = 1 m/s, v_t = 3 m/s, mu = 0.1)
has a rigid-body answer: the tangential impulse is mu times the normal impulse, so the rebound
spin is omega R = (5/2) mu J_n / m. With the LIGGGHTS law the tangential damping is added without
a cap while the spring alone sticks, and the Coulomb cap uses |F_n| while the damped normal force
pulls at the end of the contact: the sphere spins too fast (+44 % at e = 0.3, +16.5 % at e = 0.5).
"""

from __future__ import annotations

import numpy as np
import pytest

from granfail import ConfigError, Simulator, SimulatorOptions
from tests.helpers import R, make, sphere_on_floor

VN, VT, MU = 1.0, 3.0, 0.1
SPEC: dict = {}
BOTH = {"tangential_cap": "total", "limit_damping": True}


def _impact(backend: str, restitution: float, model: dict) -> tuple[np.ndarray, np.ndarray]:
    scene = sphere_on_floor(friction=MU, restitution=restitution, velocity=(VT, 0.0, -VN), height=R + 1e-6,
                            gravity=0.0)
    sim = make(backend, scene, dt=1e-8, impact_velocity=1.1 * np.hypot(VN, VT), **model)
    sim.step(10_100)  # 1 us to touch, then about 20 contact times
    snap = sim.snapshot()
    assert len(snap.wall_contacts) == 0, "still in contact"
    return snap.velocities[0], snap.angular_velocities[0]


def _spin_excess(v: np.ndarray, w: np.ndarray) -> float:
    """Rebound spin over the rigid-body spin for the impact's own normal impulse, minus 1."""
    normal_impulse_per_mass = v[2] + VN
    return w[1] * R / (2.5 * MU * normal_impulse_per_mass) - 1.0


def test_default_law_spins_too_fast_on_both_backends(backend):
    """The artefact the options exist for, measured where the issue measured it (e = 0.5)."""
    v, w = _impact(backend, 0.5, SPEC)
    assert v[2] / VN == pytest.approx(0.5, rel=1e-3)
    assert _spin_excess(v, w) == pytest.approx(0.165, abs=0.005)


@pytest.mark.parametrize("restitution", [0.3, 0.5, 0.7, 0.9])
def test_both_options_give_the_rigid_body_impulse_ratio(restitution):
    v, w = _impact("numba", restitution, BOTH)
    assert abs(_spin_excess(v, w)) < 0.02
    # the slip velocity drops by mu J_n / m as well (gross sliding throughout)
    assert (VT - v[0]) / (MU * (v[2] + VN)) == pytest.approx(1.0, abs=0.02)


def test_limit_damping_raises_the_restitution_at_low_e():
    """Without the attractive tail the sphere leaves faster than the damping's e says (0.397 for
    e = 0.3): the mapping e -> damping assumes the tail. Measured, so that it is documented
    (LIGGGHTS ``limitForce on`` gives the same 0.3971)."""
    v, _ = _impact("numba", 0.3, {"limit_damping": True})
    assert v[2] / VN == pytest.approx(0.397, abs=0.002)


def test_each_option_alone_is_not_enough():
    """Total cap alone: the tensile tail still brings friction; limit alone: damping still uncapped."""
    for model, low in (({"tangential_cap": "total"}, 0.10), ({"limit_damping": True}, 0.20)):
        v, w = _impact("numba", 0.3, model)
        assert _spin_excess(v, w) > low, model


def test_total_cap_keeps_sliding_to_rolling():
    """A sphere launched sliding on a plane rolls at 5/7 of its speed (any Coulomb law must give it)."""
    v0, mu = 0.5, 0.3
    scene = sphere_on_floor(friction=mu, restitution=0.3, velocity=(v0, 0.0, 0.0))
    sim = make("numba", scene, dt=2e-7, **BOTH)
    sim.step(int(1.5 * 2 * v0 / (7 * mu * 9.81) / 2e-7))
    snap = sim.snapshot()
    assert snap.velocities[0, 0] == pytest.approx(5.0 / 7.0 * v0, rel=0.01)
    assert snap.angular_velocities[0, 1] * R == pytest.approx(snap.velocities[0, 0], rel=0.01)


def test_total_cap_sticking_contact_rolls_a_pushed_sphere():
    """A horizontal push F through the centre, well inside the friction limit: the contact sticks
    and the sphere rolls with a = (5/7) F / m, friction -(2/7) F (the cap changes only sliding)."""
    scene = sphere_on_floor(friction=0.5, restitution=0.5)
    sim = make("numba", scene, dt=2e-7, **BOTH)
    sim.step(5000)
    snap0 = sim.snapshot()
    x0, t0 = snap0.positions[0, 0], sim.time
    push = 0.2 * float(snap0.masses[0] * 9.81)
    from granfail import ExternalForce

    sim.set_external_force(ExternalForce("ball", constant=(push, 0.0, 0.0)))
    sim.step(20000)
    snap = sim.snapshot()
    t = sim.time - t0
    assert snap.positions[0, 0] - x0 == pytest.approx(0.5 * 5 / 7 * push / snap.masses[0] * t * t, rel=0.01)
    assert snap.wall_contacts.tangential_force[0, 0] == pytest.approx(-2 / 7 * push, rel=0.01)
    assert not snap.wall_contacts.sliding[0]


@pytest.mark.parametrize("option, value", [("tangential_cap", "total"), ("limit_damping", True)])
def test_liggghts_refuses_the_options_before_starting(monkeypatch, option, value):
    # refused before the program is looked for: the same error with or without LIGGGHTS installed
    monkeypatch.setenv("PATH", "")
    with pytest.raises(ConfigError, match=f"{option} = {value!r} is not available on the LIGGGHTS backend"):
        Simulator.create("liggghts", sphere_on_floor(), dt=1e-7, **{option: value})


def test_options_are_validated_and_stored():
    with pytest.raises(ConfigError, match="tangential_cap = 'both'; allowed: 'spring', 'total'"):
        SimulatorOptions(tangential_cap="both")
    with pytest.raises(ConfigError, match="limit_damping = 'yes' must be True or False"):
        SimulatorOptions(limit_damping="yes")
    opts = SimulatorOptions(dt=1e-7, **BOTH)
    assert SimulatorOptions.from_mapping(opts.to_dict()) == opts
    assert not opts.spec_contact_law and SimulatorOptions().spec_contact_law
    sim = Simulator.create("numba", sphere_on_floor(), dt=1e-7, **BOTH)
    assert sim.options.tangential_cap == "total" and sim.options.limit_damping


_COMPILES_ONLY_WHAT_IS_USED = """
import numpy as np
from numba import njit
from granfail.backends.numba import pair_lanes, stores, wall_lanes

@njit(error_model="numpy")  # (inlined lane code takes its caller's error model)
def lanes(blk, buf, law):
    pair_lanes.lane_forces(blk, buf, 0, 4, True, True, 1e-6, law, True)

blk = np.zeros(stores.PAIR_FIELDS * stores.BATCH)
buf = np.zeros(stores.LANE_FIELDS * stores.BATCH)
lanes(blk, buf, None)
print(len(pair_lanes.lane_forces_with_options.signatures), end=" ")
lanes(blk, buf, (True, False))
print(len(pair_lanes.lane_forces_with_options.signatures))
"""


def test_runs_of_the_spec_law_do_not_compile_the_options_loops(tmp_path):
    # a fresh process and cache: what the first run on a machine compiles
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", _COMPILES_ONLY_WHAT_IS_USED], env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["0", "1"]  # not for the SPEC law (law=None); once an option is on
