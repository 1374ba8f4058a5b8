"""d_W2 on diagrams of a real run (issue 12): exact against POT, and bounded in time where they moved.

The diagrams are those of ``benchmarks/ph.py``'s real-run case (a demo run's pull snapshots,
whole bed and SPEC slabs, cached in ``benchmarks/data/ph_real_run_diagrams.npz``).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from granfail.ph import wasserstein
from granfail.ph.distances import _exact_matching



def pot(a, b):
    gw = pytest.importorskip("gudhi.wasserstein")
    pytest.importorskip("ot")
    return gw.wasserstein_distance(-a, -b, order=2, internal_p=np.inf)


def far_pair(dg, gap=10.0):
    fp = dg["F_p"]
    later = np.flatnonzero(fp >= fp[0] + gap)
    assert later.size, "the cached run must reach 10 F_0"
    return 0, int(later[0])


@pytest.mark.parametrize("region, dim", [("slab0", 1), ("slab4", 1), ("slab2", 0), ("whole", 0)])
def test_consecutive_real_pairs_match_pot(dg, region, dim):
    for k in (3, 11):
        a, b = dg[f"s{k}_{region}_d{dim}"], dg[f"s{k + 1}_{region}_d{dim}"]
        assert len(a) > 50
        ref = pot(a, b)
        assert wasserstein(a, b) == pytest.approx(ref, rel=1e-12)
        # The sparse solver and its certificate on their own (no POT anywhere).
        total, _ = _exact_matching(a, b, 2.0, use_pot=False)
        assert math.sqrt(total) == pytest.approx(ref, rel=1e-12)


def test_moved_diagrams_are_exact_and_bounded_by_pot(dg):
    # A snapshot against the one 10 F_0 later: the fast path cannot certify within its bound,
    # so the cost must stay that of POT plus the bounded extra work.
    i, j = far_pair(dg)
    a, b = dg[f"s{i}_slab4_d1"], dg[f"s{j}_slab4_d1"]
    assert len(a) * len(b) > 250_000  # past the size handed to POT at once: the fast path runs
    wasserstein(a[:5], b[:5])
    ours, ref_t = [], []
    for _ in range(3):  # interleaved, best of 3: the CI machine is shared
        t = time.perf_counter()
        w = wasserstein(a, b)
        ours.append(time.perf_counter() - t)
        t = time.perf_counter()
        ref = pot(a, b)
        ref_t.append(time.perf_counter() - t)
    assert w == pytest.approx(ref, rel=1e-12)
    assert min(ours) <= 1.5 * min(ref_t) + 0.05


@pytest.mark.parametrize("start", [0, 4, 8])
def test_far_slab_pairs_certify_within_the_bound(dg, start):
    # The real run's hardest slab pairs (slab1 beta_1, 10 F_0 apart) need 1.9-2.3 work units per
    # dense entry: within the bound they certify (at 2.4-2.7x POT) instead of paying the fast
    # path and POT both (0.45-0.8x POT with the former bound of 0.8).
    from granfail.ph._exact import exact_matching

    fp = dg["F_p"]
    j = int(np.flatnonzero(fp >= fp[start] + 10.0)[0])
    a, b = dg[f"s{start}_slab1_d1"], dg[f"s{j}_slab1_d1"]
    info = {}
    total, _ = exact_matching(a, b, 2.0, info=info, want_match=False)
    assert info["path"] == "certified"
    assert math.sqrt(total) == pytest.approx(pot(a, b), rel=1e-12)
