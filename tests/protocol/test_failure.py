import numpy as np
import pytest

from granfail.protocol import FailureDetector


def _detector():
    # Rises in m, velocity in m/s, window in s.
    return FailureDetector(z0=0.0, first_motion_rise=1e-4, escape_rise=1e-3, escape_velocity=0.03,
                           velocity_window=0.01)


def test_slow_creep_does_not_fire_escape():
    det = _detector()
    fired = []
    # Creep at 1 mm/s for 5 s: 5 mm of rise (5 x escape_rise) but far below the escape speed.
    for k, t in enumerate(np.arange(0.0, 5.0, 0.001)):
        fired += det.update(t, 2.0 * t, 1e-3 * t)
    assert fired == ["first_motion"]
    assert det.escape is None
    assert det.first_motion["F_p"] == pytest.approx(0.2, abs=0.003)


def test_jump_fires_once_after_first_motion():
    det = _detector()
    events = []
    for t in np.arange(0.0, 1.0, 0.001):
        # At rest until 0.5 s, then moving up at 0.1 m/s.
        z = 0.0 if t < 0.5 else 0.1 * (t - 0.5)
        events += [(name, t) for name in det.update(t, 10.0 * t, z)]
    names = [n for n, _ in events]
    assert names == ["first_motion", "escape"]
    t_first, t_escape = events[0][1], events[1][1]
    assert t_first < t_escape
    # The rise reaches 1 mm at 0.51 s; the window is full of motion by then.
    assert t_escape == pytest.approx(0.51, abs=0.0015)
    assert det.escape["F_p"] == pytest.approx(5.1, abs=0.015)
    assert det.escape["velocity"] >= 0.03


def test_vibration_without_rise_does_not_fire():
    det = _detector()
    t = np.arange(0.0, 1.0, 0.0005)
    z = 5e-5 * np.sin(2 * np.pi * 200 * t)   # fast, but only 0.05 mm amplitude
    assert sum((det.update(a, a, b) for a, b in zip(t, z)), []) == []


def test_state_round_trip_continues_identically():
    a = _detector()
    for t in np.arange(0.0, 0.505, 0.001):
        a.update(t, t, 0.0 if t < 0.5 else 0.1 * (t - 0.5))
    b = FailureDetector.from_state(a.state())
    for t in np.arange(0.505, 0.6, 0.001):
        z = 0.1 * (t - 0.5)
        assert a.update(t, t, z) == b.update(t, t, z)
    assert a.state() == b.state()


def test_contradicting_rises_rejected():
    with pytest.raises(ValueError, match="escape_rise"):
        FailureDetector(0.0, first_motion_rise=1e-3, escape_rise=1e-4, escape_velocity=0.1, velocity_window=0.1)
