"""Long cross-checks: the same motion on LIGGGHTS and on the Numba backend, compared over the
whole run (every 10,000 steps of 100,000), not at step 0 only.

A bead on an incline (gravity tilted) just inside and just outside the rolling limit
``tan(theta) = 7/2 mu``: inside it rolls without slipping, its contact sticking with the
tangential spring loaded near the Coulomb limit while the contact point moves round the bead
(the history is carried and projected every step); outside it slides at the limit. Both
backends must follow the same trajectory to round-off, and the analytic rigid-body motion to the
contact's compliance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.backends.liggghts_helpers import R, make, needs_liggghts, numba_or_skip, sphere_on_floor

pytestmark = needs_liggghts

MU = 0.1
STEPS, EVERY, DT = 100_000, 10_000, 1e-6


def _trajectory(backend: str, theta: float) -> np.ndarray:
    g = (9.81 * math.sin(theta), 0.0, -9.81 * math.cos(theta))
    rows = []
    with make(backend, sphere_on_floor(z=R - 2e-7, gravity=g, friction=MU), dt=DT) as sim:
        for _ in range(STEPS // EVERY):
            sim.step(EVERY)
            s = sim.snapshot()
            rows.append(np.r_[s.time, s.positions[0], s.velocities[0], s.angular_velocities[0]])
    return np.array(rows)


@pytest.mark.parametrize("limit_fraction, rolls", [(0.98, True), (1.02, False)], ids=["rolls", "slides"])
def test_bead_on_an_incline_near_the_friction_limit(limit_fraction, rolls):
    numba_or_skip()
    theta = math.atan(limit_fraction * 3.5 * MU)
    lig, num = _trajectory("liggghts", theta), _trajectory("numba", theta)
    # the two engines: the same trajectory to round-off over the whole run
    for col, what in ((1, "x"), (4, "v_x"), (8, "spin_y")):
        scale = np.abs(lig[:, col]).max()
        assert np.abs(num[:, col] - lig[:, col]).max() <= 1e-11 * scale, what
    # and the rigid-body motion: rolling, a = 5/7 g sin(theta), v = omega R; sliding, a = g
    # (sin - mu cos), omega R grows at 5/2 mu g cos(theta)
    t = num[:, 0]
    g = 9.81
    if rolls:
        a, spin = 5.0 / 7.0 * g * math.sin(theta), 5.0 / 7.0 * g * math.sin(theta) / R
    else:
        a, spin = g * (math.sin(theta) - MU * math.cos(theta)), 2.5 * MU * g * math.cos(theta) / R
    # (slopes between samples: the first microseconds, while the contact settles, shift the
    # velocity by a constant that the rigid-body motion does not have)
    np.testing.assert_allclose(np.diff(num[:, 4]) / np.diff(t), a, rtol=1e-3)
    np.testing.assert_allclose(np.diff(num[:, 8]) / np.diff(t), spin, rtol=1e-3)
    np.testing.assert_allclose(num[:, 4], a * t, rtol=5e-3)
    slip = num[:, 4] - num[:, 8] * R
    if rolls:
        assert np.abs(slip).max() < 1e-3 * np.abs(num[:, 4]).max()
    else:
        # the slip grows at g cos(theta) (tan(theta) - 7/2 mu): slowly, this close to the limit
        rate = g * math.cos(theta) * (math.tan(theta) - 3.5 * MU)
        np.testing.assert_allclose(np.diff(slip) / np.diff(t), rate, rtol=0.02)
