"""FMU speed (issue: RocketFMU and Recovery FMUs).

- cost of one communication step of RocketFMU in a bare fmpy loop (doStep + reading x, altitude,
  vx, vy, mass, thrust, cd, landed), beyond the model's own integration work: <= 15 us.
- RocketFMU through fmpy's simulate_fmu (enterprise, 85 deg, rk4, dt 0.01 s, comm step 0.05 s,
  launch to landing): <= 1.5x the in-process library run of the same flight, side by side.
- the coupled ndrt-2020 flight to landing at a 0.01 s comm step: <= 3x the same coupled flight
  run in-process.
- rocketfmu's loader (the FMU's binary, forwarding to pythonfmu's): at most 0.5 us added per FMI
  call, against pythonfmu's binary loaded directly, the same calls side by side.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from timing import interleaved

from rocketfmu import build_model, load_preset
from rocketfmu.core.stepper import FlightStepper
from rocketfmu.fmu.master import FmuInstance, build_fmus, recovery_from_config, run_coupled
from rocketfmu.simulate import Settings, simulate


def run(quick: bool = False):
    tmp = Path(tempfile.mkdtemp(prefix="bench-fmu-"))
    rocket_fmu, recovery_fmu = build_fmus(tmp)
    rows = []
    n = 5 if quick else 11

    # 1. bare loop: per comm step = doStep + getReal(7) + getBoolean(1); minus the model's own work
    #    (the same FlightStepper.advance calls made directly, in-process).
    fmu = FmuInstance(rocket_fmu, "bare")
    fmu.initialize(0.0, {"method": 2, "dt": 0.01})
    vr = [fmu.vr(n_) for n_ in ("x", "altitude", "vx", "vy", "mass", "thrust", "cd")]
    vr_landed = [fmu.vr("landed")]
    steps = 6000  # 60 s at 0.01 s: enterprise is in flight throughout

    saved = fmu.fmu.getFMUstate()

    def bare():
        fmu.fmu.setFMUstate(saved)
        t = 0.0
        for k in range(steps):
            fmu.fmu.doStep(t, 0.01)
            fmu.fmu.getReal(vr)
            fmu.fmu.getBoolean(vr_landed)
            t = (k + 1) * 0.01

    stepper = FlightStepper(build_model(load_preset("enterprise")), "pp", "rk4", 0.01)
    s0 = stepper.start()[0]

    def model_only():
        s = s0
        for k in range(steps):
            s, _ = stepper.advance(s, (k + 1) * 0.01)

    times = interleaved({"fmu": bare, "model": model_only}, 3 if quick else 7)
    fmu.close()
    per_step_us = (times["fmu"] - times["model"]) / steps * 1e6
    rows.append(dict(name="RocketFMU comm step in a bare fmpy loop, beyond the model's work", value=per_step_us,
                     unit="us", target="<= 15 us",
                     note=f"fmpy loop {times['fmu'] / steps * 1e6:.1f} us/step, model alone "
                          f"{times['model'] / steps * 1e6:.1f} us/step", **{"pass": per_step_us <= 15}))

    # 1b. the loader's cost per call: the same getReal calls through the loader and directly into
    #     pythonfmu's binary (a copy of the unpacked FMU with that binary in the slot).
    import shutil

    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    from rocketfmu.fmu.master import _capturing_callbacks

    direct_dir = Path(extract(str(rocket_fmu)))
    lib = direct_dir / "binaries/linux64"
    shutil.copy(lib / "RocketFMU.pythonfmu.so", lib / "RocketFMU.so")
    md_fmu = FmuInstance(rocket_fmu, "loader")
    md_fmu.initialize(0.0, {})
    logs: list = []
    direct = FMU2Slave(guid=md_fmu.md.guid, unzipDirectory=str(direct_dir), modelIdentifier="RocketFMU",
                       instanceName="direct")
    cb = _capturing_callbacks(logs)
    direct.instantiate(callbacks=cb)
    direct.setupExperiment(startTime=0.0)
    direct.enterInitializationMode()
    direct.exitInitializationMode()
    one = [md_fmu.vr("altitude")]
    calls = 20000

    def via_loader():
        g = md_fmu.fmu.getReal
        for _ in range(calls):
            g(one)

    def via_pythonfmu():
        g = direct.getReal
        for _ in range(calls):
            g(one)

    times = interleaved({"loader": via_loader, "direct": via_pythonfmu}, 5 if quick else 11)
    added_us = (times["loader"] - times["direct"]) / calls * 1e6
    rows.append(dict(name="loader overhead per FMI call (getReal, loader vs pythonfmu's binary directly)",
                     value=added_us, unit="us", target="<= 0.5 us",
                     note=f"{times['loader'] / calls * 1e6:.2f} vs {times['direct'] / calls * 1e6:.2f} us per call",
                     **{"pass": added_us <= 0.5}))
    md_fmu.close()

    # 2. simulate_fmu vs the library
    from fmpy import simulate_fmu
    from fmpy.fmi2 import FMU2Slave  # noqa: F401  (imported once, outside the timing)

    ent = build_model(load_preset("enterprise"))
    times = interleaved({
        # stop at the first communication point after landing (62.69 s), as the library run stops
        "fmu": lambda: simulate_fmu(str(rocket_fmu), stop_time=62.75, output_interval=0.05,
                                    start_values={"method": 2, "dt": 0.01}),
        "library": lambda: simulate(ent, Settings(frame="pp", method="rk4", dt_s=0.01)),
    }, n)
    ratio = times["fmu"] / times["library"]
    rows.append(dict(name="simulate_fmu / library (enterprise rk4 dt 0.01, comm 0.05)", value=ratio, unit="x",
                     target="<= 1.5x", note=f"fmu {times['fmu'] * 1e3:.0f} ms, library {times['library'] * 1e3:.0f} ms",
                     **{"pass": ratio <= 1.5}))

    # 3. coupled ndrt-2020, comm step 0.01 s: fmpy master vs in-process
    cfg = load_preset("ndrt-2020")
    rec = recovery_from_config(cfg)
    ndrt = build_model(cfg)
    times = interleaved({
        "fmu": lambda: run_coupled(rocket_fmu, recovery_fmu, {"preset": "ndrt-2020"}, rec, step_s=0.01),
        "library": lambda: simulate(ndrt, Settings(method="rk4", dt_s=0.01), recovery=rec),
    }, 3 if quick else 7)
    ratio = times["fmu"] / times["library"]
    rows.append(dict(name="coupled ndrt-2020 fmpy master / in-process (comm 0.01 s)", value=ratio, unit="x",
                     target="<= 3x", note=f"fmu {times['fmu'] * 1e3:.0f} ms, in-process {times['library'] * 1e3:.0f} ms",
                     **{"pass": ratio <= 3}))
    return rows
