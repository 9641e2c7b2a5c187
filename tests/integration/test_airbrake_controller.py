"""The built-in apogee-targeting air-brake controller (issue 24, phase 2;
flight.airbrakes.ApogeeController): flown in-process, it meets a reachable target apogee within
1 % on three rockets with three air-brake tables, with exact and with noisy barometric readings;
a target out of reach warns once with the reachable range.

The rockets and their tables (each a rocket file written here; the tables in tests/data/airbrakes/,
origin in tests/data/README.md):

- ``irec-calisto``: the irec preset (thesis appendix, 5772 N for 3.95 s, 'small-fins' drag) with
  RocketPy's Calisto air brakes (data/rockets/calisto/air_brakes_cd.csv, MIT licence), added to
  the rocket's drag (override_rocket_drag = false, as RocketPy's air-brakes guide flies it) on
  Calisto's own reference area pi 0.0635^2 m^2 (radius 127/2000 m there, reference_area=None);
- ``ndrt-flatplate``: the ndrt-2020 preset (Cd 0.44) with a MADE-UP table: Cd_b = 1.2 L on
  0.01 m^2 (a flat plate normal to the flow has Cd about 1.2, Hoerner, Fluid-Dynamic Drag, 1965,
  ch. 3; the open area taken proportional to the level), the same at every Mach;
- ``camoes-like``: the irec preset's motor and masses with Camoes' diameter (0.143 m: radius
  0.0715 m in RocketPy's docs/examples/camoes_flight_sim.ipynb) and the Cd(Mach) of the table's
  closed row (level 0, Mach 0.1-1.1, held past), with RocketPy's Camoes air-brake table
  (data/rockets/camoes/drag_airbrakes.csv, MIT), the whole vehicle's Cd with the brakes at each
  level, so override_rocket_drag = true on the rocket's area, as the notebook flies it.

What noise does (measured on irec with the flat-plate table of test_airbrakes_flight.py, target
150 m below the no-brake apogee, 8 seeds each, max_rate_per_s 2): exact readings -0.02 %; altitude
noise of 0.1 / 0.3 / 0.5 / 1.0 m rms gives -0.30 / -0.61 / -0.90 / -1.48 % (standard deviation
across seeds 0.01 to 0.10 %): a bias low, not scatter.  The velocity is the difference of two noisy altitudes
0.1 s apart (rms sqrt(2) sigma / 0.1 s, 7 m/s at 0.5 m), the demanded level swings with it and is
clipped at 0 when the needed level is small, so on average the brakes open more than needed.  The
further the target from the no-brake apogee, the smaller the relative bias (1000 m below: -0.11
to -0.41 % for the same noises).  A delay of 0.1-0.5 s changes the apogee by < 0.001 %: along a
coast the predicted apogee of an older reading is nearly that of the current one.
"""

import math
import warnings
from pathlib import Path

import pytest

from rocketfmu import build_model, load_rocket
from rocketfmu.core.errors import DataWarning
from rocketfmu.flight.airbrakes import AirbrakeSettings, ApogeeController, airbrake_settings
from rocketfmu.flight.recovery import RecoverySettings
from rocketfmu.flight.simulate import simulate
from rocketfmu.rocket.config import preset_path

DATA = Path(__file__).resolve().parents[1] / "data" / "airbrakes"
# irec and the Camoes-like rocket open their brakes near Mach 2.2, past the RocketPy tables' last
# Mach 1.1: the Cd is held there and simulate warns so (test_airbrakes_flight.py tests that warning);
# here the controller's accuracy is the subject.
pytestmark = pytest.mark.filterwarnings("ignore:.*the air brakes flew open at Mach")
FLAT_PLATE = "deployment_level,mach,cd\n0,0,0\n0,2,0\n1,0,1.2\n1,2,1.2\n"  # made up: see the docstring

CAMOES_BODY = """name = "camoes-like"
structure_length_m = 2.77
[launch]
angle_deg = 85.0
rail_length_m = 3.0
[drag]
mach = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1]
cd = [0.7692, 0.7508, 0.7445, 0.7492, 0.7454, 0.7036, 0.6810, 0.6578, 0.6574, 0.8350, 0.8610]
[[stage]]
diameter_m = 0.143
structure_mass_kg = 17.592
propellant_mass_kg = 9.425
average_thrust_n = 5772.1
burn_time_s = 3.95
"""

ROCKETS = {
    # name: (rocket file text without [airbrakes], drag file, [airbrakes] lines besides drag_file)
    "irec-calisto": (preset_path("irec").read_text(), DATA / "calisto_air_brakes_cd.csv",
                     f"reference_area_m2 = {math.pi * 0.0635 ** 2!r}\noverride_rocket_drag = false\n"),
    # its motor_file made absolute (the preset's is relative to the presets' folder)
    "ndrt-flatplate": (preset_path("ndrt-2020").read_text().replace(
        'motor_file = "', f'motor_file = "{preset_path("ndrt-2020").parent.as_posix()}/'), None,
        "reference_area_m2 = 0.01\n"),
    "camoes-like": (CAMOES_BODY, DATA / "camoes_drag_airbrakes.csv", "override_rocket_drag = true\n"),
}


def rocket_file(tmp_path, name, controller_lines):
    body, drag, extra = ROCKETS[name]
    if drag is None:
        drag = tmp_path / "flat_plate.csv"
        drag.write_text(FLAT_PLATE)
    p = tmp_path / f"{name}.toml"
    # The preset's own [recovery] (ndrt) is not flown: simulate gets no recovery= here.
    p.write_text(body + f'\n[airbrakes]\ndrag_file = "{drag.as_posix()}"\nmax_rate_per_s = 2.0\n' + extra
                 + controller_lines)
    return p


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """Each rocket's model and its apogee with the brakes closed (no [airbrakes] flown), m."""
    d = tmp_path_factory.mktemp("targets")
    out = {}
    for name in ROCKETS:
        m = build_model(load_rocket(rocket_file(d, name, "schedule = [[0.0, 0.0]]\n")))
        out[name] = (m, simulate(m).summary.apogee_m)
    return out


def fly(model, target, **kw):
    c = ApogeeController(AirbrakeSettings(target_apogee_m=target, max_rate_per_s=2.0, **kw), model)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)  # a reachable target warns of nothing
        warnings.filterwarnings("ignore", ".*the air brakes flew open at Mach")  # see pytestmark
        r = simulate(model, controller=c)
    return r, c


@pytest.mark.parametrize("name", list(ROCKETS))
@pytest.mark.parametrize("noise_m, seed", [(0.0, None), (0.3, 20261217)])
def test_reaches_target_within_1_percent(models, name, noise_m, seed):
    """A target 150 m below the no-brake apogee is met within 1 % (the brief's bound); exact
    readings measured within 0.05 %, 0.3 m of noise within 0.31 % (low on irec and Camoes, high on ndrt)."""
    model, free = models[name]
    target = free - 150.0
    r, c = fly(model, target, sensor_noise_m=noise_m, seed=seed)
    apo = r.summary.apogee_m
    assert apo == pytest.approx(target, rel=0.01), (apo, target)
    lo, hi = c.reach_m
    assert lo < target < hi
    # the brakes did work: opened after burnout, closed from apogee, and the apogee is below free
    assert r.airbrake_level.max() > 0.0 and apo < free - 50.0
    assert (r.airbrake_level[r.t <= c.burnout_time_s] == 0.0).all()
    assert (r.airbrake_level[r.t > r.summary.apogee_time_s + 1e-9] == 0.0).all()
    if noise_m == 0.0:
        # regression bound, measured 0.02-0.03 % on all three
        assert abs(apo - target) / target < 0.002, (apo, target)


@pytest.mark.parametrize("name", list(ROCKETS))
def test_deeper_target(models, name):
    """A target halfway between the full-brake and the no-brake apogees (as predicted at burnout)
    is met within 1 % too."""
    model, free = models[name]
    _, c0 = fly(model, free - 150.0)
    lo, hi = c0.reach_m
    target = 0.5 * (lo + min(hi, free))
    r, _ = fly(model, target)
    assert r.summary.apogee_m == pytest.approx(target, rel=0.01)


def test_noise_is_seeded_and_delay_tolerated(models):
    """The same seed flies the same flight; a 0.3 s reading delay still meets the target within 1 %."""
    model, free = models["irec-calisto"]
    target = free - 150.0
    a = fly(model, target, sensor_noise_m=0.5, seed=7)[0].summary.apogee_m
    b = fly(model, target, sensor_noise_m=0.5, seed=7)[0].summary.apogee_m
    c = fly(model, target, sensor_noise_m=0.5, seed=8)[0].summary.apogee_m
    assert a == b and a != c
    d = fly(model, target, sensor_delay_s=0.3)[0].summary.apogee_m
    assert d == pytest.approx(target, rel=0.01)


@pytest.mark.parametrize("offset_m, level", [(+500.0, 0.0), (None, 1.0)])
def test_out_of_reach_warns_with_the_range(models, offset_m, level):
    """Above the no-brake apogee: one warning naming the range, brakes closed all the way;
    far below (100 m AGL): one warning, brakes fully open from burnout (at 2/s) to apogee."""
    model, free = models["irec-calisto"]
    target = free + offset_m if offset_m is not None else 100.0
    c = ApogeeController(AirbrakeSettings(target_apogee_m=target, max_rate_per_s=2.0), model)
    with pytest.warns(DataWarning) as rec:
        r = simulate(model, controller=c)
    msgs = [str(w.message) for w in rec if "target_apogee_m" in str(w.message)]
    assert len(msgs) == 1, msgs
    lo, hi = c.reach_m
    assert f"{lo:.1f}..{hi:.1f} m AGL" in msgs[0] and "out of reach" in msgs[0]
    assert lo < hi
    coast = (r.t > c.burnout_time_s + 1.0) & (r.t < r.summary.apogee_time_s)
    assert (r.airbrake_level[coast] == level).all()


def test_rocket_file_flies_the_target(tmp_path):
    """A rocket file's target_apogee_m flies through airbrake_settings and simulate(airbrakes=)
    beside the recovery logic, as every in-process command does; the CLI's report names it."""
    from rocketfmu.cli.simulate import airbrake_dict, airbrake_text

    free = simulate(build_model(load_rocket(rocket_file(tmp_path, "ndrt-flatplate", "schedule = [[0.0, 0.0]]\n"))))
    target = free.summary.apogee_m - 150.0
    (tmp_path / "t").mkdir()
    cfg = load_rocket(rocket_file(tmp_path / "t", "ndrt-flatplate", f"target_apogee_m = {target!r}\n"))
    s = airbrake_settings(cfg)
    assert s.target_apogee_m == target and s.schedule == ()
    r = simulate(build_model(cfg), airbrakes=s, recovery=RecoverySettings(drogue_cd_area_m2=0.438))
    assert r.summary.apogee_m == pytest.approx(target, rel=0.01)
    assert r.summary.drogue_time_s == pytest.approx(r.summary.apogee_time_s, abs=1e-9)
    d = airbrake_dict(cfg, r)
    assert d["controller"] == "target_apogee" and d["target_apogee_m"] == target and d["schedule"] is None
    assert d["apogee_error_m"] == pytest.approx(r.summary.apogee_m - target, abs=1e-9)
    text = airbrake_text(cfg, r)
    assert f"target apogee {target:.1f} m AGL" in text and "apogee" in text


# ---------------------------------------------------------------------------------------------
# the compiled controller (core/native/rkbrake.c) against the Python one

CASES = {
    "schedule": AirbrakeSettings(((0.0, 0.0), (5.0, 1.0), (9.0, 0.3), (14.0, 0.8)), 10.0, 2.0),
    "target": AirbrakeSettings((), 10.0, 2.0, target_apogee_m=6770.0),
    "noise": AirbrakeSettings((), 10.0, 2.0, target_apogee_m=6700.0, sensor_noise_m=2.0, seed=7),
    "noise+delay": AirbrakeSettings((), 20.0, 1.0, target_apogee_m=6700.0, sensor_noise_m=0.5,
                                    sensor_delay_s=0.3, seed=3),
}


@pytest.mark.skipif(not __import__("rocketfmu.core.accel", fromlist=["x"]).AVAILABLE,
                    reason="compiled kernel not built")
@pytest.mark.parametrize("recovery", [None, RecoverySettings(0.5, 1.0, 10.0, 300.0, 1.0)])
@pytest.mark.parametrize("case", list(CASES))
def test_compiled_controller_flies_the_python_controllers_flight(models, monkeypatch, case, recovery):
    """With the kernel the controller is core/native/rkbrake.c's, sampled between the kernel's steps;
    the same flight with the Python controller between the same kernel's steps (its compiled twin
    switched off) is the same to the bit: apogee, landing, every row's level, the log."""
    import numpy as np

    from rocketfmu.flight import airbrakes as ab

    model = models["irec-calisto"][0]
    settings = CASES[case]
    compiled = simulate(model, airbrakes=settings, recovery=recovery)
    c = ab.airbrake_controller(settings, model)
    assert c.kernel_brakes() is not None
    monkeypatch.setattr(ab.SampledAirbrakeController, "_make_compiled", lambda self, *a, **k: None)
    python = simulate(model, airbrakes=settings, recovery=recovery)
    assert compiled.summary.apogee_m == python.summary.apogee_m
    assert compiled.summary.landing_time_s == python.summary.landing_time_s
    assert np.array_equal(compiled.t, python.t) and np.array_equal(compiled.airbrake_level, python.airbrake_level)
    assert compiled.airbrake_level.max() > 0.1  # the brakes did open


def test_pure_python_flies_the_compiled_controllers_flight(models, tmp_path):
    """Without the kernel (ROCKETFMU_PURE_PYTHON, as an FMU on a host without the compiled file)
    every part runs in Python: the noisy, delayed controller's flight agrees with the compiled one
    to 1e-9 (the same noise: flight.airbrakes.NoiseSource is rkbrake.c's generator)."""
    import json
    import os
    import subprocess
    import sys

    path = rocket_file(tmp_path, "irec-calisto", "target_apogee_m = 6700.0\nsensor_noise_m = 0.5\n"
                       "sensor_delay_s = 0.3\nseed = 3\nsampling_rate_hz = 20\n")
    script = ("import json, sys, warnings; warnings.simplefilter('ignore')\n"
              "from rocketfmu import build_model, load_rocket\n"
              "from rocketfmu.flight.airbrakes import airbrake_settings\n"
              "from rocketfmu.flight.simulate import simulate\n"
              "cfg = load_rocket(sys.argv[1]); r = simulate(build_model(cfg), airbrakes=airbrake_settings(cfg))\n"
              "print(json.dumps([r.summary.apogee_m, float(r.airbrake_level.max()), len(r.t)]))\n")
    out = {}
    for mode in ("compiled", "pure"):
        env = dict(os.environ)
        env.pop("ROCKETFMU_PURE_PYTHON", None)
        if mode == "pure":
            env["ROCKETFMU_PURE_PYTHON"] = "1"
        r = subprocess.run([sys.executable, "-c", script, str(path)], capture_output=True, text=True, env=env,
                           timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
        out[mode] = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["pure"][0] == pytest.approx(out["compiled"][0], rel=1e-9)
    assert out["pure"][1] == pytest.approx(out["compiled"][1], rel=1e-9)
    assert out["pure"][2] == out["compiled"][2]


def test_noise_source_is_splitmix64_box_muller():
    """flight.airbrakes.NoiseSource: splitmix64's first outputs for seed 0 are those published with
    the generator (Vigna's reference splitmix64.c: 0xe220a8397b1dcdaf, 0x6e789e6aa1b965f4); the
    normals have mean 0 and standard deviation 1 (20000 draws: within 4 standard errors)."""
    from rocketfmu.flight.airbrakes import NoiseSource

    n = NoiseSource(0)
    u1, u2 = n._next(), n._next()
    assert u1 == ((0xE220A8397B1DCDAF >> 11) + 0.5) * 2.0 ** -53
    assert u2 == ((0x6E789E6AA1B965F4 >> 11) + 0.5) * 2.0 ** -53
    g = NoiseSource(12345)
    xs = [g.gauss() for _ in range(20000)]
    mean = sum(xs) / len(xs)
    sd = math.sqrt(sum((x - mean) ** 2 for x in xs) / (len(xs) - 1))
    assert abs(mean) < 4 / math.sqrt(len(xs)) and abs(sd - 1.0) < 4 / math.sqrt(2 * len(xs))
