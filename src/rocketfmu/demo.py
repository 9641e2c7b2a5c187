"""``make demo``: the main job on built-in defaults, printing where its outputs are.

Flies the thesis preset ``enterprise`` (85 deg, pp frame, rk45), writes its summary
(JSON), time series (CSV) and plot (PNG); builds RocketFMU.fmu and Recovery.fmu (Python inside) and
their native twins (compiled C, for this machine's platform) and flies ndrt-2020 with its
parachutes through each pair in fmpy.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .cli.simulate import summary_dict
from .outputs.export import write_csv
from .files import atomic_open
from .outputs.plots import plot_flight
from .rocket import build_model, load_preset
from .flight.simulate import settings_for, simulate


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rocketfmu.demo")
    ap.add_argument("--out", type=Path, default=Path("out/demo"))
    ap.add_argument("--preset", default="enterprise")
    ap.add_argument("--no-fmu", action="store_true", help="skip building the FMUs and the coupled flight")
    args = ap.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_preset(args.preset)
    result = simulate(build_model(cfg), settings_for(cfg), name=cfg.name)
    s = result.summary
    summary_path = out / f"{cfg.name}-summary.json"
    with atomic_open(summary_path) as fh:
        json.dump(summary_dict(cfg, result), fh, indent=2)
    csv_path = write_csv(result, out / f"{cfg.name}.csv")
    png_path = plot_flight(result, out / f"{cfg.name}.png")
    print(f"{cfg.name} at {cfg.angle_deg:g} deg ({result.settings.frame}/{result.settings.method}): "
          f"apogee {s.apogee_m:.1f} m at {s.apogee_time_s:.2f} s, landing {s.landing_distance_m:.1f} m "
          f"downrange at {s.landing_time_s:.2f} s, max speed {s.max_speed_m_s:.1f} m/s (Mach {s.max_mach:.2f})")
    outputs = [summary_path, csv_path, png_path]
    if not args.no_fmu:
        outputs += _fmu_demo(out)
    print("outputs:")
    for p in outputs:
        print(f"  {p}")
    return 0


def _fmu_demo(out: Path) -> list[Path]:
    """Build the FMUs and fly ndrt-2020 with its parachutes, RocketFMU + Recovery in fmpy."""
    from .fmu.master import build_fmus, recovery_from_config, run_coupled

    rocket_fmu, recovery_fmu = build_fmus(out / "fmu")
    cfg = load_preset("ndrt-2020")
    rec = recovery_from_config(cfg)
    r = run_coupled(rocket_fmu, recovery_fmu, {"preset": "ndrt-2020"}, rec, step_s=0.01)
    s = r.summary
    print(f"ndrt-2020 coupled flight (RocketFMU + Recovery.fmu in fmpy, 0.01 s): apogee {s.apogee_m:.1f} m at "
          f"{s.apogee_time_s:.2f} s, drogue {s.drogue_time_s:.2f} s, main {s.main_time_s:.2f} s, landing at "
          f"{s.landing_time_s:.2f} s, {s.landing_speed_m_s:.2f} m/s")
    path = out / "ndrt-2020-cosim.json"
    with atomic_open(path) as fh:
        json.dump({"rocket": "ndrt-2020", **s.as_dict()}, fh, indent=2)
    from .fmu.native.rocket_build import build_native_fmus, host_platform

    native_rocket, native_recovery = build_native_fmus(out / "fmu-native", platforms=(host_platform(),))
    n = run_coupled(native_rocket, native_recovery, {"preset": "ndrt-2020"}, rec, step_s=0.01).summary
    # Like for like: both pairs fly the rocket's attitude (weathercocking)
    gap = max(abs(n.apogee_m - s.apogee_m), abs(n.landing_time_s - s.landing_time_s))
    print(f"ndrt-2020 coupled flight, native FMUs (compiled C, no Python): apogee {n.apogee_m:.1f} m, landing at "
          f"{n.landing_time_s:.2f} s; largest difference from the Python FMUs {gap:.1e} (m, s)")
    native_path = out / "ndrt-2020-cosim-native.json"
    with atomic_open(native_path) as fh:
        json.dump({"rocket": "ndrt-2020", "fmu": "native", **n.as_dict()}, fh, indent=2)
    return [rocket_fmu, recovery_fmu, path, native_rocket, native_recovery, native_path]


if __name__ == "__main__":
    raise SystemExit(main())
