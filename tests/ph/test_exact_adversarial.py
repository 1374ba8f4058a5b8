"""The exact matching (granfail.ph._exact) on inputs chosen to break it, against POT (GUDHI).

Each case runs the solver's own paths with POT switched off: every positive-gain pair (small
problems), and the sparse path with its certificate (``all_pairs=0``), so that a wrong dual or a
missed pair shows as a wrong value instead of being hidden by the POT fallback.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from granfail.ph import wasserstein
from granfail.ph.distances import _exact_matching



def pot(a, b, order=2.0):
    gw = pytest.importorskip("gudhi.wasserstein")
    pytest.importorskip("ot")
    return gw.wasserstein_distance(-np.asarray(a), -np.asarray(b), order=order, internal_p=np.inf)


def ours_all_paths(a, b, order=2.0):
    """Values of the all-pairs path, the sparse path, and the public function."""
    a, b = np.asarray(a, float).reshape(-1, 2), np.asarray(b, float).reshape(-1, 2)
    out = []
    for all_pairs in (1 << 40, 0):
        total, _ = _exact_matching(a, b, order, use_pot=False, all_pairs=all_pairs)
        out.append(total ** (1.0 / order))
    out.append(wasserstein(a, b, order=order))
    return out


def assert_exact(a, b, order=2.0, rel=1e-12):
    ref = pot(a, b, order)
    for w in ours_all_paths(a, b, order):
        assert w == pytest.approx(ref, rel=rel, abs=1e-300)


def line_diagram(rng, n, off=0.03):
    """Mostly points on D = 0 (as beta_1 of a contact network), a few off the line."""
    births = np.sort(10.0 ** rng.uniform(-3, 0.6, n))
    deaths = np.where(rng.random(n) < off, births * rng.random(n) ** 2, 0.0)
    return np.stack([births, deaths], 1)


def test_empty_and_one_sided():
    empty = np.zeros((0, 2))
    a = np.array([[3.0, 1.0], [2.0, 0.0], [1.0, 1.0]])
    assert wasserstein(empty, empty) == 0.0
    for w in ours_all_paths(a, empty):
        assert w == pytest.approx(math.sqrt(1.0 + 1.0), rel=1e-15)
    for w in ours_all_paths(empty, a):
        assert w == pytest.approx(math.sqrt(2.0), rel=1e-15)
    total, match = _exact_matching(a, empty, 2.0)
    assert sorted(match[:, 0].tolist()) == [0, 1, 2] and np.all(match[:, 1] == -1)


def test_identical_diagrams_are_at_distance_zero():
    rng = np.random.default_rng(3)
    a = line_diagram(rng, 900)
    for w in ours_all_paths(a, a):
        assert w == 0.0
    dup = np.repeat(a[:50], 4, axis=0)  # every point four times
    for w in ours_all_paths(dup, dup[::-1]):
        assert w == 0.0


def test_points_on_the_diagonal():
    rng = np.random.default_rng(5)
    b = rng.uniform(0, 5, 300)
    a = np.stack([b, b], 1)  # all on the diagonal: cost 0 to it
    c = line_diagram(rng, 250)
    c[:40, 1] = c[:40, 0]
    assert_exact(a, c)
    assert_exact(c, a)
    for w in ours_all_paths(a, a[::-1] * 1.5):
        assert w == 0.0


@pytest.mark.parametrize("order", [1.0, 2.0, 3.0])
def test_many_ties_on_a_grid(order):
    # Integer coordinates: many equal distances, equal gains, degenerate duals.
    rng = np.random.default_rng(int(order))
    def grid(n):
        b = rng.integers(1, 40, n).astype(float)
        d = np.where(rng.random(n) < 0.7, 0.0, np.floor(b * rng.random(n)))
        return np.stack([b, d], 1)
    a, b = grid(700), grid(650)
    assert_exact(a, b, order)


def test_all_points_moved_far():
    # Every point moved: births scaled by 1.4 and jittered, a tenth of the points replaced.
    rng = np.random.default_rng(9)
    a = line_diagram(rng, 1500)
    b = a * np.array([1.4, 1.0]) * (1 + 0.05 * rng.standard_normal((1500, 1)))
    b[b[:, 1] > b[:, 0], 1] = 0.0
    b[::10] = line_diagram(rng, 150)
    assert_exact(a, b)


def test_drifting_line_with_off_line_points():
    # The structure of consecutive snapshots: the line points' births drift by a common factor.
    rng = np.random.default_rng(11)
    a = line_diagram(rng, 1200, off=0.05)
    b = a * 1.03
    b[:, 0] += 1e-4 * rng.standard_normal(1200)
    b = b[rng.permutation(1200)[:1150]]
    for order in (1.0, 2.0):
        assert_exact(a, b, order)


@pytest.mark.parametrize("k", [4, 21])
def test_whole_bed_beta1_sparse_path_is_exact(dg, k):
    # The large real case, through the sparse path and its certificate alone (no POT).
    a, b = dg[f"s{k}_whole_d1"], dg[f"s{k + 1}_whole_d1"]
    assert len(a) > 2000
    total, match = _exact_matching(a, b, 2.0, use_pot=False)
    assert math.sqrt(total) == pytest.approx(pot(a, b), rel=1e-12)
    assert sorted(match[match[:, 0] >= 0, 0].tolist()) == list(range(len(a)))
    assert sorted(match[match[:, 1] >= 0, 1].tolist()) == list(range(len(b)))


@pytest.mark.parametrize("order", [1.0, 2.0, 3.0])
def test_small_problems_in_one_kernel(order):
    # Few points on D = 0 (as beta_0): the one-call path (granfail.ph._small), with ties.
    rng = np.random.default_rng(30 + int(order))
    for n, m in ((1, 1), (3, 7), (60, 55), (150, 140)):
        b1, b2 = rng.integers(2, 25, n).astype(float), rng.integers(2, 25, m).astype(float)
        a = np.stack([b1, np.floor(b1 * rng.random(n))], 1)
        b = np.stack([b2, np.floor(b2 * rng.random(m))], 1)
        info = {}
        total, match = _exact_matching(a, b, order, info=info)
        assert info["path"] == "all_pairs"
        assert total ** (1.0 / order) == pytest.approx(pot(a, b, order), rel=1e-12)
        assert sorted(match[match[:, 0] >= 0, 0].tolist()) == list(range(n))


@pytest.mark.parametrize("budget, rounds", [(0.002, 64), (10.0, 1)])
def test_hand_over_to_pot_is_exact_and_bounded(dg, monkeypatch, budget, rounds):
    # A far pair (10 F_0 apart) with the bound (or the certificate rounds) cut so the hand-over
    # must happen: the value is POT's, and the fast path stopped within its bound (plus at most
    # one search: the check is between searches).
    import granfail.ph._exact as ex
    pytest.importorskip("ot")
    fp = dg["F_p"]
    j = int(np.flatnonzero(fp >= fp[0] + 10.0)[0])
    a, b = dg["s0_slab1_d1"], dg[f"s{j}_slab1_d1"]
    n, m = len(a), len(b)
    monkeypatch.setattr(ex, "POP_BUDGET", budget)
    info = {}
    total, match = ex.exact_matching(a, b, 2.0, max_rounds=rounds, info=info)
    assert info["path"] == "pot"
    assert math.sqrt(total) == pytest.approx(pot(a, b), rel=1e-12)
    if rounds > 1:
        bound = ex.work_bound(n, m)
        assert bound == int(budget * (n + 1) * (m + 1)) + 10 * (n + m)  # slab size: no growth
        assert info["pops"] <= info["work"] <= bound + 4 * (n + m) + 0.02 * n * m
    assert sorted(match[match[:, 0] >= 0, 0].tolist()) == list(range(n))


def test_work_bound_grows_with_size_only_above_the_slab_size():
    import granfail.ph._exact as ex

    per_entry = [ex.work_bound(n, n) / (n + 1) ** 2 for n in (100, 430, 1300, 2600)]
    assert per_entry[0] == pytest.approx(ex.POP_BUDGET, rel=0.1)
    assert per_entry[1] == pytest.approx(ex.POP_BUDGET, rel=0.05)
    assert per_entry[1] < per_entry[2] < per_entry[3] < 2 * ex.POP_BUDGET


def test_whole_bed_pair_needing_many_certificates_certifies(dg):
    # Whole bed beta_1, snapshots 28 -> 29: 41 certificates, about 3.7 units per dense entry.
    # Under the former flat bound (3.0) it handed over to POT at 0.7x POT's time; the bound
    # grown with size lets it certify.
    import granfail.ph._exact as ex

    pytest.importorskip("ot")
    a, b = dg["s28_whole_d1"], dg["s29_whole_d1"]
    info = {}
    total, _ = ex.exact_matching(a, b, 2.0, info=info, want_match=False)
    assert info["path"] == "certified"
    assert info["work"] <= ex.work_bound(len(a), len(b))
    assert math.sqrt(total) == pytest.approx(pot(a, b), rel=1e-12)


def test_small_kernel_counts_the_line_points_itself():
    # The one-call kernel solves only when a side has fewer than MIN_LINE points on D = 0 and
    # otherwise declines (nothing solved), so that the line warm start takes the problem.
    import granfail.ph._exact as ex
    from granfail.ph._small import small_matching

    rng = np.random.default_rng(41)
    a, b = line_diagram(rng, 120, off=0.2), line_diagram(rng, 110, off=0.2)
    assert min((a[:, 1] == 0).sum(), (b[:, 1] == 0).sum()) >= ex.MIN_LINE
    total, mate_r, solved = small_matching(a, b, 2.0, ex.MIN_LINE)
    assert not solved and mate_r.size == 0
    info = {}
    total, _ = ex.exact_matching(a, b, 2.0, info=info)
    assert info["pops"] > 0  # the line warm start's solve ran
    assert math.sqrt(total) == pytest.approx(pot(a, b), rel=1e-12)
    # One side below MIN_LINE: solved in the kernel, every point accounted for.
    c = a.copy()
    c[ex.MIN_LINE // 2:, 1] = 0.5 * c[ex.MIN_LINE // 2:, 0]
    total, mate_r, solved = small_matching(c, b, 2.0, ex.MIN_LINE)
    assert solved and mate_r.size == len(c)
    assert math.sqrt(total) == pytest.approx(pot(c, b), rel=1e-12)


def test_adjacency_of_grouped_pairs_is_the_pairs_themselves():
    from granfail.ph._hungarian import adjacency

    src = np.array([0, 0, 2, 2, 2, 3])
    dst = np.array([4, 1, 0, 3, 2, 1])
    w = np.arange(6.0)
    ptr, idx, ww = adjacency(5, src, dst, w)
    assert ptr.tolist() == [0, 2, 2, 5, 6, 6] and idx is dst and ww is w
    perm = np.array([5, 2, 0, 4, 1, 3])  # the same pairs, not grouped
    ptr2, idx2, ww2 = adjacency(5, src[perm], dst[perm], w[perm])
    assert ptr2.tolist() == ptr.tolist()
    for i in range(5):
        s = slice(ptr[i], ptr[i + 1])
        assert sorted(zip(idx2[s], ww2[s])) == sorted(zip(dst[s], w[s]))


def test_searches_ending_at_their_first_pop():
    # Cold searches that end at once (a free nearest partner, or the diagonal first), next to
    # ones that need the heap (two points wanting one partner), with ties: values against POT.
    a = np.array([[5.0, 4.0], [5.1, 4.0], [9.0, 1.0], [3.0, 2.9], [7.0, 6.0], [7.0, 6.0]])
    b = np.array([[5.05, 4.0], [9.2, 1.1], [3.0, 2.0], [7.0, 6.0], [20.0, 0.0]])
    for x, y in ((a, b), (b, a), (a, a[::-1]), (a[:1], b[:1])):
        for order in (1.0, 2.0, 3.0):
            assert_exact(x, y, order)


@pytest.mark.parametrize("region, k", [("slab1", 12), ("slab3", 30), ("slab4", 24)])
def test_searches_by_birth_across_both_sides_are_exact(dg, monkeypatch, region, k):
    # Slab-sized problems search their deficient points by birth across both sides; the value
    # is the same as with rows first, then columns, and POT's.
    import granfail.ph._exact as ex

    a, b = dg[f"s{k}_{region}_d1"], dg[f"s{k + 1}_{region}_d1"]
    key_r, key_c = ex._search_keys(a, b)
    assert key_r.size == len(a) and key_c.size == len(b)
    on_a, on_b = a[:, 1] == 0, b[:, 1] == 0
    off_max = max(key_r[~on_a].max(), key_c[~on_b].max())
    assert key_r[on_a].min() > off_max  # off-line points first, both sides together
    assert key_c[on_b].min() > key_r[on_a].max()  # then the line rows, then the line columns
    by_birth, _ = ex.exact_matching(a, b, 2.0, use_pot=False, want_match=False)
    monkeypatch.setattr(ex, "BY_BIRTH_MAX", 0)
    assert ex._search_keys(a, b)[0].size == 0
    by_side, _ = ex.exact_matching(a, b, 2.0, use_pot=False, want_match=False)
    assert math.sqrt(by_birth) == pytest.approx(pot(a, b), rel=1e-12)
    assert by_birth == pytest.approx(by_side, rel=1e-12)
