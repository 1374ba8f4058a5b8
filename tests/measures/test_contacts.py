import numpy as np
import pytest

from granfail.measures import BrokenContactWindow, broken_fraction, contact_pairs, contact_stats

from .helpers import B, I, contacts, snapshot


def _snap():
    pos = [[0, 0, 0.5], [1, 0, 0.5], [2, 0, 0.5], [0, 1, 0.5]]
    pair = contacts([0, 1, 0], [1, 2, 3],
                    fn=[[3, 0, 0], [0, 4, 0], [0, 0, 0]],
                    ft=[[0, 1, 0], [0, 0, 2], [0, 0, 5]],
                    sliding=[True, False, False])
    return snapshot(pos, [0.5, 0.5, 0.5, 0.5], [I, B, B, B], pair=pair)


def test_contact_stats_values():
    s = contact_stats(_snap())
    assert s.n_contacts == 3
    assert s.normal_mean == pytest.approx(7.0 / 3.0)
    assert s.tangential_mean == pytest.approx(8.0 / 3.0)
    # The zero-normal contact has no ratio and is left out: (1/3 + 2/4) / 2.
    assert s.ratio_mean == pytest.approx((1 / 3 + 0.5) / 2)
    assert s.sliding_fraction == pytest.approx(1 / 3)


def test_contact_stats_empty_is_nan():
    snap = snapshot([[0, 0, 1.0]], [0.5], [I])
    s = contact_stats(snap)
    assert s.n_contacts == 0 and np.isnan(s.normal_mean) and np.isnan(s.sliding_fraction)


def test_contact_pairs_orderless_and_broken_fraction():
    keys = contact_pairs(_snap())
    assert keys.tolist() == sorted([0 * 4 + 1, 1 * 4 + 2, 0 * 4 + 3])
    later = [np.array([1]), np.array([1, 6])]
    assert broken_fraction(keys, later) == pytest.approx(2 / 3)
    assert np.isnan(broken_fraction(np.zeros(0, np.int64), later))


def test_broken_window_closes_on_time_and_restores():
    w = BrokenContactWindow(1.0)
    assert w.feed(0.0, np.array([1, 2, 3, 4])) is None
    assert w.feed(0.5, np.array([1, 2, 3])) is None        # 4 broke
    w2 = BrokenContactWindow.from_state(w.state())
    for obj in (w, w2):
        assert obj.feed(1.0, np.array([1, 2, 5])) == pytest.approx(0.5)   # 3 and 4 broke
        assert obj.last == pytest.approx(0.5)
        # The next window starts from the contacts at t = 1.
        assert obj.feed(2.0, np.array([5])) == pytest.approx(2 / 3)
