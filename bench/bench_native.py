"""The native FMU (compiled C, no Python): its cost per communication step in a C host against a
compiled RK4 step of the same kind of equations, and fmpy's runs of it against the library.

Figures (issue 22), each measured side by side in this process:
  1. C host: doStep (one rk4 step of 0.01 s inside) + fmi2GetReal of 8 outputs, per step, against
     bench/native/rk4_ref.c's one RK4 step (target: at most 5 times);
  2. fmpy's simulate_fmu of the native RocketFMU against the library's in-process flight, with fmpy's
     floor (the do-nothing NullFMU) beside it;
  3. the coupled NDRT flight (native RocketFMU + Recovery) in our master against the in-process flight
     with the same parachutes;
  4. the FMI 3.0 communication step (host3.c: fmi3DoStep + one fmi3GetFloat64 of the same 8 outputs,
     no event mode, no early return) against the FMI 2.0 one of figure 1, same preset, rk4, dt, frame
     (issue 25's target: at most 1.2 times).
"""

from __future__ import annotations

import importlib.util
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def _load(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run(quick: bool = False):
    from fmpy import read_model_description, simulate_fmu

    from rocketfmu.fmu.master import recovery_from_config, run_coupled
    from rocketfmu.fmu.native import description as D
    from rocketfmu.fmu.native.rocket_build import build_native_fmus
    from rocketfmu.flight.simulate import Settings, simulate
    from rocketfmu.rocket import build_model, load_preset
    from rocketfmu.flight.recovery import RecoverySettings
    from timing import interleaved

    sys.path.insert(0, str(HERE / "native"))
    native_run = _load("rocketfmu_bench_native_run", HERE / "native" / "run.py")
    host_build = _load("rocketfmu_native_host_build", ROOT / "tests" / "fmu" / "native_host" / "build.py")
    null_fmu = _load("rocketfmu_bench_null_fmu", HERE / "native" / "null_fmu.py")

    tmp = Path(tempfile.mkdtemp(prefix="bench-native-"))
    rocket_fmu, recovery_fmu = build_native_fmus(tmp / "fmu", platforms=("linux64",))
    tree = tmp / "RocketFMU"
    zipfile.ZipFile(rocket_fmu).extractall(tree)
    guid = read_model_description(str(rocket_fmu)).guid
    vr = {v.name: v.vr for v in D.variables("rocket")}
    host = host_build.build_host("linux64", tmp / "host")
    outs = [vr[n] for n in ("x", "altitude", "vx", "vy", "speed", "mass", "thrust", "cd")]
    rows = []
    repeat = 3 if quick else 7

    # 1. per communication step in a C host; enterprise is in flight for 60 s (no landing inside)
    def host_step(frame):
        # frame 1 = xy: the reference's equations (rk4_ref.c flies the planar x-y state); pp adds the
        # velocity angles' sines and cosines to every derivative
        return native_run.measure(host, tree, "RocketFMU", guid, stop_s=50.0, step_s=0.01, outputs=outs,
                                  repeat=repeat, extra=["--int", f"{vr['method']}=2", "--int", f"{vr['frame']}={frame}",
                                                        "--real", f"{vr['dt']}=0.01"])

    import statistics

    steps, steps_pp, refs = [], [], []
    for _ in range(3):  # interleaved: host, reference, host, ...
        steps.append(host_step(1))
        refs.append(native_run.rk4_step_seconds(work=tmp / "rk4"))
        steps_pp.append(host_step(2))
    step, ref, step_pp = statistics.median(steps), statistics.median(refs), statistics.median(steps_pp)
    null_tree = null_fmu.build_tree(tmp / "NullFMU", ("linux64",))
    floor = native_run.measure(host, null_tree, null_fmu.MODEL_IDENTIFIER, null_fmu.GUID, stop_s=50.0, step_s=0.01,
                               repeat=repeat)
    # 4. FMI 3.0's step beside FMI 2.0's, interleaved, the same flight (figure 1's setup)
    rocket3, _ = build_native_fmus(tmp / "fmu3", platforms=("linux64",), fmi=3)
    tree3 = tmp / "RocketFMU3"
    zipfile.ZipFile(rocket3).extractall(tree3)
    token3 = read_model_description(str(rocket3)).guid
    host3 = host_build.build_host3("linux64", tmp / "host")
    steps2, steps3 = [], []
    for _ in range(3):
        steps2.append(host_step(1))
        steps3.append(native_run.measure(host3, tree3, "RocketFMU", token3, stop_s=50.0, step_s=0.01, outputs=outs,
                                         repeat=repeat, extra=["--int", f"{vr['method']}=2", "--int",
                                                               f"{vr['frame']}=1", "--real", f"{vr['dt']}=0.01"]))
    s2, s3 = statistics.median(steps2), statistics.median(steps3)

    rows.append({"name": "native FMU comm step in a C host / compiled RK4 step", "value": step / ref, "unit": "x",
                 "target": "<= 5", "pass": step / ref <= 5.0,
                 "note": f"{step * 1e6:.2f} us per doStep+8 outputs (xy; pp {step_pp * 1e6:.2f} us), RK4 reference "
                         f"{ref * 1e6:.3f} us, host floor (NullFMU) {floor * 1e9:.0f} ns"})

    rows.append({"name": "FMI 3.0 comm step (host3) / FMI 2.0 comm step (host), native RocketFMU", "value": s3 / s2,
                 "unit": "x", "target": "<= 1.2", "pass": s3 / s2 <= 1.2,
                 "note": f"FMI 3.0 {s3 * 1e6:.3f} us, FMI 2.0 {s2 * 1e6:.3f} us per step + 8 Float64 outputs "
                         "(enterprise, rk4, dt 0.01 s, frame xy; median of 3 interleaved runs, each the fastest "
                         f"of {repeat})"})

    # 2. fmpy's simulate_fmu against the library, NDRT (no parachutes: the FMU alone)
    cfg = load_preset("ndrt-2020")
    model = build_model(cfg)
    settings = Settings(frame="pp", method="rk4", dt_s=0.01)
    null_fmu_file = null_fmu.build(tmp / "nullfmu", ("linux64",))

    def fmu_run():
        simulate_fmu(str(rocket_fmu), start_values={"preset": "ndrt-2020"}, stop_time=40.0, output_interval=0.05,
                     step_size=0.05, output=["altitude", "apogee"])

    def library():
        simulate(model, settings)

    def floor_run():
        simulate_fmu(str(null_fmu_file), stop_time=40.0, output_interval=0.05, step_size=0.05)

    t = interleaved({"fmu": fmu_run, "library": library, "floor": floor_run}, repeat)
    note = (f"native {t['fmu'] * 1e3:.1f} ms, library {t['library'] * 1e3:.2f} ms, fmpy's floor (NullFMU, same "
            f"steps) {t['floor'] * 1e3:.1f} ms")
    rows.append({"name": "simulate_fmu(native RocketFMU) / library flight (NDRT, 800 comm steps)",
                 "value": t["fmu"] / t["library"], "unit": "x", "target": "recorded", "note": note})

    # 3. the coupled NDRT flight in our master against in-process
    rec = recovery_from_config(cfg)
    settings_rec = RecoverySettings(**rec.__dict__)

    def coupled():
        run_coupled(rocket_fmu, recovery_fmu, {"preset": "ndrt-2020", "method": 2, "dt": 0.01}, rec, step_s=0.01)

    def inproc():
        simulate(model, settings, recovery=settings_rec)

    t = interleaved({"coupled": coupled, "inproc": inproc}, repeat)
    rows.append({"name": "coupled NDRT, native FMUs in our master / in-process flight",
                 "value": t["coupled"] / t["inproc"], "unit": "x", "target": "recorded",
                 "note": f"coupled {t['coupled'] * 1e3:.1f} ms, in-process {t['inproc'] * 1e3:.2f} ms (step 0.01 s)"})
    return rows
