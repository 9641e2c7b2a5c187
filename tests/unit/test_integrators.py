"""The Butcher tableaux, and each method's order on y' = -y (exact solution exp(-t))."""

import math
from fractions import Fraction

import pytest

from rocketfmu.core.integrators import METHODS, N_STATE


@pytest.mark.parametrize("name", list(METHODS))
def test_tableau_consistency(name):
    m = METHODS[name]
    assert sum(Fraction(b) for b in m.B) == 1
    for a_row, c in zip(m.A, m.C):
        assert sum(Fraction(a) for a in a_row) == Fraction(c)
    if m.E is not None:
        assert sum(Fraction(e) for e in m.E) == 0  # both weight rows sum to one


def _decay(t, y, p):
    return tuple(-v for v in y)


def _integrate(method, h, t_end=1.0):
    y = (1.0,) * N_STATE
    t = 0.0
    n = round(t_end / h)
    for _ in range(n):
        y = method.step(_decay, t, y, h, None, _decay(t, y, None))[0]
        t += h
    return y[0]


@pytest.mark.parametrize("name, order", [("euler", 1), ("rk4", 4), ("rk45", 5)])
def test_observed_order(name, order):
    m = METHODS[name]
    exact = math.exp(-1.0)
    e1 = abs(_integrate(m, 0.1) - exact)
    e2 = abs(_integrate(m, 0.05) - exact)
    observed = math.log2(e1 / e2)
    # Asymptotic order within 0.15 at these step sizes (y' = -y is smooth).
    assert observed == pytest.approx(order, abs=0.15)


def test_dp45_error_estimate_is_fourth_order_difference():
    m = METHODS["rk45"]
    y = (1.0,) * N_STATE
    _, k_last, err = m.step(_decay, 0.0, y, 0.1, None, _decay(0.0, y, None))
    assert k_last is not None  # FSAL
    # The embedded estimate is small and nonzero for a smooth problem at h = 0.1.
    assert 0.0 < abs(err[0]) < 1e-6
