"""Static NACA 0012 curves against MODEL.md §3 reference values, symmetry and smoothness."""

from __future__ import annotations

import numpy as np
import pytest

from blade_rig_sim.model.airfoil import static_curves

ALPHA_DEG = np.array([12, 14, 15.6, 16, 20, 24, 28, 40])
CLS = [1.1902, 1.1953, 1.1325, 1.1280, 1.0838, 1.0413, 1.0005, 0.8873]
DCL = [0.0099, 0.2048, 0.4276, 0.4721, 0.9163, 1.3589, 1.7997, 3.1130]
CMS = [0, -0.0198, -0.0752, -0.0807, -0.1018, -0.1231, -0.1613, -0.2759]


def test_reference_table() -> None:
    c = static_curves(np.radians(ALPHA_DEG))
    np.testing.assert_allclose(c.cl, CLS, atol=1.5e-4)
    np.testing.assert_allclose(c.dcl, DCL, atol=1.5e-4)
    np.testing.assert_allclose(c.cm, CMS, atol=1.5e-4)


def test_default_b1_b2_moment_values_on_13_to_16_deg() -> None:
    c = static_curves(np.radians([13, 13.5, 14, 14.5, 15, 15.5, 16]))
    np.testing.assert_allclose(c.cm, [0, -0.0056, -0.0198, -0.0384, -0.0574, -0.0729, -0.0807],
                               atol=1e-4)


def test_odd_symmetry() -> None:
    a = np.radians(np.linspace(0.1, 60, 300))
    pos, neg = static_curves(a), static_curves(-a)
    np.testing.assert_array_equal(neg.cl, -pos.cl)
    np.testing.assert_array_equal(neg.dcm, -pos.dcm)
    np.testing.assert_array_equal(neg.dcl_alpha, pos.dcl_alpha)


def test_linear_range_has_no_deficit() -> None:
    c = static_curves(np.radians(np.linspace(-9.99, 9.99, 101)))
    assert np.all(c.dcl == 0) and np.all(c.dcl_alpha == 0)
    np.testing.assert_allclose(c.cl, 5.73 * c.alpha)


@pytest.mark.parametrize("alpha_deg", [11.0, 13.7, 14.5, 18.0, 22.0, 30.0, -17.0])
def test_slopes_match_finite_differences(alpha_deg: float) -> None:
    h = 1e-7
    a = np.radians(alpha_deg)
    c0, c1, c = static_curves(a - h), static_curves(a + h), static_curves(a)
    fd_l = float((c1.dcl - c0.dcl) / (2 * h))
    fd_m = float((c1.dcm - c0.dcm) / (2 * h))
    assert float(c.dcl_alpha) == pytest.approx(fd_l, rel=1e-5, abs=1e-6)
    assert float(c.dcm_alpha) == pytest.approx(fd_m, rel=1e-5, abs=1e-6)


@pytest.mark.parametrize("edge_deg", [10.0, 13.0, 15.6, 16.0, 24.0])
def test_continuous_at_the_breakpoints(edge_deg: float) -> None:
    eps = np.radians(1e-9)
    a = np.radians(edge_deg)
    lo, hi = static_curves(a - eps), static_curves(a + eps)
    assert float(hi.cl) == pytest.approx(float(lo.cl), abs=3e-4)
    assert float(hi.cm) == pytest.approx(float(lo.cm), abs=3e-4)
