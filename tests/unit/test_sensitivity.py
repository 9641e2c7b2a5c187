"""Sobol sensitivity (analysis.sensitivity) on functions with known indices, through the code
path the flights take (Saltelli sample -> model(cases) -> SALib analysis); the landing ellipse
against a drawn 2-D normal sample."""

import math

import numpy as np
import pytest

pytest.importorskip("SALib")

from rocketfmu.analysis.sensitivity import (FailedRuns, analyze, base_rows, flights_for, landing_ellipses,  # noqa: E402
                                            read_indices, salib_problem, saltelli_sample, write_indices)
from rocketfmu.analysis.studies import Distribution, sigma_ellipse  # noqa: E402
from rocketfmu.core.errors import ConfigError, DataWarning  # noqa: E402

A, B = 7.0, 0.1


def ishigami(cases):
    """Ishigami & Homma (1990): sin x1 + a sin^2 x2 + b x3^4 sin x1, x_i ~ U(-pi, pi)."""
    return [{"y": math.sin(c["x1"]) + A * math.sin(c["x2"]) ** 2 + B * c["x3"] ** 4 * math.sin(c["x1"]),
             "error": None} for c in cases]


def ishigami_exact(a=A, b=B):
    """Analytic partial variances (Sobol & Levitan 1999; Saltelli et al. 2008, Global Sensitivity
    Analysis: The Primer, sec. 4.9): S1 = (V1, V2, 0) / V, ST = (V1 + V13, V2, V13) / V."""
    pi4, pi8 = math.pi ** 4, math.pi ** 8
    v1 = 0.5 * (1.0 + b * pi4 / 5.0) ** 2
    v2 = a * a / 8.0
    v13 = b * b * pi8 * (1.0 / 18.0 - 1.0 / 50.0)
    v = a * a / 8.0 + b * pi4 / 5.0 + b * b * pi8 / 18.0 + 0.5
    return [v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v]


def test_ishigami_formulas_give_the_published_values():
    s1, st = ishigami_exact()
    # the values quoted for a = 7, b = 0.1 (e.g. Sobol & Levitan 1999; SALib's test suite)
    assert s1 == pytest.approx([0.3139, 0.4424, 0.0], abs=1e-4)
    assert st == pytest.approx([0.5576, 0.4424, 0.2437], abs=1e-4)


def test_ishigami_indices_within_their_confidence():
    """N = 4096 (20,480 runs): the estimates lie within 0.03 of the analytic indices (the 95 %
    bootstrap half-widths at this N are 0.013-0.04), and within twice their own reported interval
    (the interval is honest)."""
    d = {f"x{i}": Distribution("uniform", -math.pi, math.pi) for i in (1, 2, 3)}
    s = analyze(ishigami, d, 4096, seed=2, outputs=("y",))
    assert len(s.rows) == flights_for(4096, 3) == 4096 * 5
    s1, st = ishigami_exact()
    for i, name in enumerate(("x1", "x2", "x3")):
        r = s.index("y", name)
        assert r["S1"] == pytest.approx(s1[i], abs=0.03), name
        assert r["ST"] == pytest.approx(st[i], abs=0.03), name
        assert abs(r["S1"] - s1[i]) <= 2 * r["S1_conf"] and abs(r["ST"] - st[i]) <= 2 * r["ST_conf"], name
        assert 0 < r["S1_conf"] < 0.05 and 0 < r["ST_conf"] < 0.05
    # x3 acts only through its interaction with x1: S1 ~ 0, ST ~ 0.24
    assert s.index("y", "x3")["ST"] - s.index("y", "x3")["S1"] > 0.15


def test_linear_function_indices_are_its_variance_shares():
    """y = sum a_i x_i with independent inputs: S1_i = ST_i = a_i^2 var_i / sum_j a_j^2 var_j.
    Normal inputs go to SALib as 'norm' [mean, sd], uniform ones as 'unif' [low, high]."""
    d = {"p": Distribution("normal", 1.0, 0.5), "q": Distribution("uniform", 0.0, 2.0),
         "r": Distribution("normal", -2.0, 1.0)}
    a = {"p": 2.0, "q": 1.0, "r": 0.5}
    var = {"p": 0.25, "q": 4.0 / 12.0, "r": 1.0}
    total = sum(a[k] ** 2 * var[k] for k in a)

    def linear(cases):
        return [{"y": sum(a[k] * c[k] for k in a), "error": None} for c in cases]

    s = analyze(linear, d, 2048, seed=5, outputs=("y",))
    x = s.x
    # the sample carries the distributions: mean and sd within 4 standard errors of 2N(D+2) ~ 10^4 draws
    n = len(x)
    assert x[:, 0].mean() == pytest.approx(1.0, abs=4 * 0.5 / math.sqrt(n))
    assert x[:, 0].std() == pytest.approx(0.5, rel=4 / math.sqrt(2 * n))
    assert x[:, 1].min() >= 0.0 and x[:, 1].max() <= 2.0
    assert x[:, 2].mean() == pytest.approx(-2.0, abs=4 * 1.0 / math.sqrt(n))
    for k in a:
        r = s.index("y", k)
        share = a[k] ** 2 * var[k] / total  # 0.632, 0.211, 0.158
        # tolerance 0.02: the 95 % half-widths at N = 2048 are 0.01-0.04 for S1 and < 0.01 for ST
        assert r["S1"] == pytest.approx(share, abs=max(0.02, r["S1_conf"])), k
        assert r["ST"] == pytest.approx(share, abs=0.02), k
    assert sum(s.index("y", k)["S1"] for k in a) == pytest.approx(1.0, abs=0.05)  # additive: the S1 sum to 1
    assert s.moments["y"]["std"] == pytest.approx(math.sqrt(total), rel=0.03)


def test_an_input_with_no_effect_has_zero_indices_and_a_constant_output_nan():
    d = {"u": Distribution("uniform", 0.0, 1.0), "v": Distribution("uniform", 0.0, 1.0)}
    s = analyze(lambda cases: [{"y": 3.0 * c["u"], "k": 1.0, "error": None} for c in cases], d, 256, seed=1,
                outputs=("y", "k"))
    assert s.index("y", "v")["ST"] == pytest.approx(0.0, abs=1e-12)
    assert s.index("y", "u")["ST"] == pytest.approx(1.0, abs=0.02)
    assert math.isnan(s.index("k", "u")["S1"])


def test_failed_runs_are_refused_with_their_count():
    d = {"u": Distribution("uniform", 0.0, 1.0)}

    def sometimes(cases):
        return [{"y": c["u"], "error": "boom" if i in (3, 7) else None} for i, c in enumerate(cases)]

    with pytest.raises(FailedRuns, match=r"2 of 24 flights failed \(first: case 3: boom\)"):
        analyze(sometimes, d, 8, seed=0, outputs=("y",))
    with pytest.raises(FailedRuns, match="1 of 24"):
        analyze(lambda cs: [{"y": math.nan if i == 5 else 1.0 + c["u"], "error": None} for i, c in enumerate(cs)],
                d, 8, seed=0, outputs=("y",))


def test_bad_problems_are_refused_in_one_line():
    with pytest.raises(ConfigError, match="constant input"):
        salib_problem({"cd_scale": Distribution("normal", 1.0, 0.0)})
    with pytest.raises(ConfigError, match="constant input"):
        salib_problem({"angle": Distribution("uniform", 80.0, 80.0)})
    with pytest.raises(ConfigError, match="at least one"):
        salib_problem({})
    with pytest.raises(ConfigError, match=r"-n 1: the base sample N must be an integer >= 2"):
        saltelli_sample({"u": Distribution("uniform", 0.0, 1.0)}, 1)
    with pytest.warns(DataWarning, match="power of 2"):
        saltelli_sample({"u": Distribution("uniform", 0.0, 1.0)}, 12, seed=0)


def test_sample_layout_and_reproducibility():
    d = {"u": Distribution("uniform", 0.0, 1.0), "v": Distribution("normal", 0.0, 1.0)}
    p, x = saltelli_sample(d, 16, seed=4)
    assert p["dists"] == ["unif", "norm"] and p["bounds"] == [[0.0, 1.0], [0.0, 1.0]]
    assert x.shape == (16 * 4, 2)
    _, x2 = saltelli_sample(d, 16, seed=4)
    assert np.array_equal(x, x2)
    ab = base_rows(16, 2)  # per block: A, A with B's u, A with B's v, B
    assert len(ab) == 32 and ab[0] == 0 and ab[1] == 3
    assert x[1, 0] == x[3, 0] and x[1, 1] == x[0, 1]  # row 1 takes u from B, v from A


@pytest.mark.parametrize("ext", ["parquet", "csv"])
def test_index_table_round_trips(tmp_path, ext):
    rows = [{"output": "apogee_m", "input": "cd_scale", "S1": 0.7, "S1_conf": 0.1, "ST": 0.72, "ST_conf": 0.05}]
    p = write_indices(rows, tmp_path / f"i.{ext}")
    assert read_indices(p) == rows
    assert not list(tmp_path.glob("*.part"))


def test_sigma_ellipse_of_a_drawn_normal_sample():
    """A drawn (not whitened) 2-D normal of covariance R diag(30^2, 10^2) R^T, R at 30 deg, n =
    4000.  Tolerances from the sample size: a semi-axis sqrt(lambda) has a relative standard
    error 1/sqrt(2n) = 1.1 % (4 SE: 4.5 %); the major-axis angle's standard error is
    sqrt(l1 l2 / n) / (l1 - l2) = 0.34 deg (4 SE: 1.4 deg); the share of points inside the
    k-sigma ellipse is 1 - exp(-k^2/2) within 4 binomial SE."""
    n, ang = 4000, math.radians(30.0)
    R = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    cov = R @ np.diag([900.0, 100.0]) @ R.T
    pts = np.random.default_rng(11).multivariate_normal([250.0, -40.0], cov, size=n)
    se_angle = math.sqrt(900.0 * 100.0 / n) / 800.0
    for k in (1.0, 2.0, 3.0):
        c, (a, b), theta = sigma_ellipse(pts, k)
        assert c == pytest.approx([250.0, -40.0], abs=4 * 30.0 / math.sqrt(n))
        assert a == pytest.approx(30.0 * k, rel=4 / math.sqrt(2 * n))
        assert b == pytest.approx(10.0 * k, rel=4 / math.sqrt(2 * n))
        d_ang = (theta - ang + math.pi / 2) % math.pi - math.pi / 2  # an axis: modulo 180 deg
        assert abs(d_ang) < 4 * se_angle
        # inside: Mahalanobis distance from the sample mean <= k
        z = pts - c
        u = z @ np.array([math.cos(theta), math.sin(theta)]) / a
        v = z @ np.array([-math.sin(theta), math.cos(theta)]) / b
        share = float(np.mean(u * u + v * v <= 1.0))
        p = 1.0 - math.exp(-k * k / 2.0)  # 0.393, 0.865, 0.989
        assert share == pytest.approx(p, abs=4 * math.sqrt(p * (1 - p) / n) + 1e-3)
    e = landing_ellipses([{"landing_east_m": x, "landing_north_m": y, "error": None} for x, y in pts])
    assert [x["k"] for x in e] == [1.0, 2.0, 3.0]
    assert e[0]["major_bearing_deg"] == pytest.approx(60.0, abs=4 * math.degrees(se_angle))  # 30 deg from east
    assert e[2]["semi_major_m"] == pytest.approx(3 * e[0]["semi_major_m"])
    assert e[0]["normal_share"] == pytest.approx(0.3935, abs=1e-4)
