"""The landing zone on the day's weather: NDRT 2020 in its ERA5 air, the launch dispersed, the
landing ellipse stretched along the day's mean wind."""

import math
from pathlib import Path

import numpy as np
import pytest

from rocketfmu.analysis.studies import Distribution, StudySpec, base_config, monte_carlo_cases, run_study, sigma_ellipse

ROOT = Path(__file__).resolve().parents[2]
ROCKET = ROOT / "flightlogs/ndrt_2020/rocket.toml"
ERA5 = ROOT / "flightlogs/ndrt_2020/ndrt_2020_weather_data_ERA5.nc"
#: Dispersions that change the apogee and so the time under the parachutes (not the wind itself).
DISPERSED = {"cd_scale": Distribution("normal", 1.0, 0.1), "thrust_scale": Distribution("normal", 1.0, 0.03),
             "dry_mass_scale": Distribution("normal", 1.0, 0.03)}


def _axis_gap_deg(a: float, b: float) -> float:
    """Angle between two axes (bearings modulo 180 deg), 0-90 deg."""
    d = (a - b) % 180.0
    return min(d, 180.0 - d)


def test_the_ellipse_follows_the_mean_wind_of_the_profile():
    """The mean wind is the average of the profile's wind vector over altitude from the pad to
    the mean apogee (the air the rocket drifts through under its parachutes), its bearing the
    direction the air moves towards.  On 2020-02-23 16:00Z it veers from 26 deg at the ground to
    68 deg at apogee; the mean is 58 deg, 12 m/s.  A flight that goes higher drifts longer, so
    the landing points spread along the wind: the ellipse's major axis lies within 15 deg of the
    mean wind (8 deg measured; it leans to the wind near apogee, where the extra drift of a higher
    flight happens), and so does the mean drift (6 deg measured; it leans to the ground wind, where
    the main chute descends slowly).  200 flights: the major-axis angle's sampling error is
    about 0.3 deg (the ellipse is 15:1)."""
    pytest.importorskip("netCDF4")
    from rocketfmu.environment import load_profile, parse_time

    # The point mass (attitude = false): with attitude the ascent's weathercocking spreads the points
    # along the ground wind too and the major axis turns to 73 deg, 15 deg from the mean wind.
    spec = StudySpec(str(ROCKET), environment=(("atmosphere_file", ERA5), ("attitude", False)))
    cfg = base_config(spec)
    rows = run_study(spec, monte_carlo_cases(DISPERSED, 200, seed=1), workers=1, progress=False)
    assert all(r["error"] is None for r in rows)
    pts = np.array([[r["landing_east_m"], r["landing_north_m"]] for r in rows])
    center, (a, b), angle = sigma_ellipse(pts, 1.0)
    major_bearing = (90.0 - math.degrees(angle)) % 180.0
    drift_bearing = math.degrees(math.atan2(center[0], center[1])) % 360.0

    apogee = float(np.mean([r["apogee_m"] for r in rows]))
    profile = load_profile(ERA5, latitude_deg=cfg.latitude_deg, longitude_deg=cfg.longitude_deg,
                           time=parse_time(cfg.launch_time))
    z = np.linspace(cfg.site_elevation_m, cfg.site_elevation_m + apogee, 201)  # m MSL
    wind = np.array([profile.at(float(h))[2:] for h in z]).mean(axis=0)  # (east, north) m/s
    wind_bearing = math.degrees(math.atan2(wind[0], wind[1])) % 360.0
    assert np.hypot(*wind) > 5.0  # a real wind to follow

    assert a > 5.0 * b  # a long, thin ellipse, not a cloud around the mean
    assert _axis_gap_deg(major_bearing, wind_bearing) < 15.0, (major_bearing, wind_bearing)
    assert abs((drift_bearing - wind_bearing + 180.0) % 360.0 - 180.0) < 15.0, (drift_bearing, wind_bearing)
    assert np.hypot(*center) > 300.0  # carried downwind, far from the pad

    # Without the day's wind (US 1976, calm) the same dispersion lands in a patch a tenth the size:
    # the ellipse's length is the wind's doing.
    calm = run_study(StudySpec(str(ROCKET)), monte_carlo_cases(DISPERSED, 60, seed=1), workers=1, progress=False)
    _, (a_calm, _), _ = sigma_ellipse(np.array([[r["landing_east_m"], r["landing_north_m"]] for r in calm]), 1.0)
    assert a_calm < 0.1 * a, (a_calm, a)
