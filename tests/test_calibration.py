"""C1 calibration over the ONERA moment constants (MODEL.md §9.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_rig_sim.report.calibration import calibrate, grid


def test_sigma_m_zero_gives_an_lco_at_12_but_breaks_c2() -> None:
    cal = calibrate(grid([-math.pi / 4, 0.0], [0.53], [-0.6]), np.arange(9.0, 25.0, 1.0))
    default, zero = cal.variants
    assert default.mu_c1 == pytest.approx((1.054, 1.054), abs=2e-3)  # §9.3: static
    assert not default.lco_c1 and default.keeps_c2(cal.onset_a_mps)
    assert zero.mu_c1 == pytest.approx((3.77, 3.77), abs=0.02)  # §9.3: σ_m = 0, LCO 3.77
    assert zero.lco_c1 and not zero.keeps_c2(cal.onset_a_mps)  # "contradicts C2"
    assert cal.ranked() == [default, zero]
    assert 0.30 < default.c1_error() < 0.32
