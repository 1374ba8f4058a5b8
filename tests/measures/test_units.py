import math

import numpy as np
import pytest

from granfail.errors import ConfigError
from granfail.units import Scales, time_unit


def test_scales_of_the_reference_bed():
    s = Scales(0.0349, 2500.0, 0.555)
    f0 = 2500.0 * 0.555 * 9.81 * math.pi * 0.0349 ** 3 / 4
    assert s.force == pytest.approx(f0, rel=1e-14)
    assert s.force == pytest.approx(0.45443, rel=1e-4)          # the value a reader can check by hand
    assert s.time == pytest.approx(math.sqrt(0.0349 / 9.81)) and s.time == time_unit(0.0349)
    assert s.velocity * s.time == pytest.approx(s.length)
    f = np.array([0.0, 1.0, 2.5])
    assert np.allclose(s.from_force(s.to_force(f)), f)
    assert s.to_force(f0 * 3) == pytest.approx(3.0)
    assert s.to_length(0.0349 * 4.18) == pytest.approx(4.18)
    assert s.to_time(s.time * 0.13) == pytest.approx(0.13)
    d = s.to_dict()
    assert d["force_N"] == s.force and d["packing_fraction"] == 0.555


@pytest.mark.parametrize("phi", [0.0, 1.0, -0.1, float("nan")])
def test_bad_packing_fraction(phi):
    with pytest.raises(ConfigError, match="packing_fraction"):
        Scales(0.0349, 2500.0, phi)
