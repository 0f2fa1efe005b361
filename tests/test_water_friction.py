"""Water properties against the ITTC 2011 table; friction lines against their exact values."""

import numpy as np
import pytest

from carene.fits.friction import hughes, ittc1957, roughness_allowance
from carene.fits.water import density, kinematic_viscosity


@pytest.mark.parametrize("re,cf", [(1e6, 0.0046875), (1e7, 0.0030000), (1e8, 0.0020833),
                                   (1e9, 0.0015306)])
def test_ittc1957(re, cf):
    assert ittc1957(re) == pytest.approx(cf, abs=5e-8)


def test_hughes():
    assert hughes(1e7) == pytest.approx(0.002672, abs=5e-7)


def test_roughness_allowance_is_the_1978_form():
    # 150 um on a 100 m hull: (105 * (1.5e-6)^(1/3) - 0.64) * 1e-3
    assert roughness_allowance(100.0) == pytest.approx((105 * 1.5e-6 ** (1 / 3) - 0.64) * 1e-3)
    assert roughness_allowance(10.0) > roughness_allowance(100.0)


def test_fresh_water_against_ittc_table():
    # ITTC 7.5-02-01-03 (2011): 15 °C, 999.10 kg/m3, 1.1386e-6 m2/s.
    assert density(15.0) == pytest.approx(999.10, abs=0.01)
    assert kinematic_viscosity(15.0) == pytest.approx(1.1386e-6, rel=5e-4)
    # Maximum density near 4 °C (999.97 kg/m3).
    t = np.linspace(0, 10, 1001)
    assert t[np.argmax(density(t))] == pytest.approx(4.0, abs=0.1)
    assert density(4.0) == pytest.approx(999.97, abs=0.01)


@pytest.mark.parametrize("t,nu", [(1, 1.7926e-6), (10, 1.3604e-6), (15, 1.1892e-6),
                                  (20, 1.0508e-6), (25, 9.3713e-7), (30, 8.4253e-7)])
def test_sea_water_viscosity_against_ittc_table(t, nu):
    # ITTC 2011 sea water (35.16504 g/kg), as quoted in public copies of the table.
    assert kinematic_viscosity(t, "sea") == pytest.approx(nu, rel=2e-3)


def test_sea_water_density():
    # Standard sea water at 15 °C is about 1026.0 kg/m3 (ITTC 2011: 1026.02).
    assert density(15.0, "sea") == pytest.approx(1026.02, abs=0.1)


def test_out_of_range_temperature_is_refused():
    with pytest.raises(ValueError, match="outside the formulas' range"):
        density(45.0)
    with pytest.raises(ValueError, match="fresh' or 'sea"):
        density(15.0, "brackish")
