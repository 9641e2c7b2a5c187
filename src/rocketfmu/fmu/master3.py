"""A small FMI 3.0 Co-Simulation master of the native Rocket and Recovery FMUs (fmpy's FMU3Slave).

It uses FMI 3.0's events so the coupled flight needs no small steps: both FMUs are instantiated
with eventModeUsed and earlyReturnAllowed.

* The Rocket FMU returns early exactly at its state events (liftoff, rail exit, apogee, landing):
  the Recovery FMU samples the rocket there (apogee: vertical velocity 0), no step later.
* The Recovery FMU announces its time events (a parachute due at apogee + delay, trigger + delay)
  in event mode (fmi3UpdateDiscreteStates' nextEventTime): the master ends the step there, and the
  Recovery FMU's drag area reaches the rocket in that step (Gauss-Seidel: Recovery first).
* The main's altitude is the Recovery logic's threshold, not a state event of the rocket: with
  locate_main the master finds the crossing itself, rolling both FMUs back (fmi3GetFMUState /
  fmi3SetFMUState) and bisecting the rocket's step to 1e-9 s.

Times in s, altitudes in m.  Standard library and fmpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..core.errors import ConfigError
from ..flight.recovery import RecoverySettings


@dataclass(frozen=True)
class Coupled3Result:
    """Times (s, -1 when it did not happen) and the master's counts."""

    landing_time_s: float
    apogee_time_s: float
    drogue_time_s: float
    main_time_s: float
    steps: int
    early_returns: int


class _Slave:
    def __init__(self, path: Path, name: str):
        from fmpy import extract, read_model_description
        from fmpy.fmi3 import FMU3Slave

        self.md = read_model_description(str(path))
        if self.md.fmiVersion != "3.0":
            raise ConfigError(f"{path}: fmiVersion {self.md.fmiVersion}, this master runs FMI 3.0 FMUs")
        self.dir = extract(str(path))
        self.vrs = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(eventModeUsed=True, earlyReturnAllowed=True)

    def vr(self, *names):
        return [self.vrs[n] for n in names]

    def event(self):
        """Event mode and back: (next event time or None, terminate)."""
        self.fmu.enterEventMode()
        _, term, _, _, defined, t_next = self.fmu.updateDiscreteStates()
        self.fmu.enterStepMode()
        return (t_next if defined else None), term

    def close(self):
        import shutil

        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def run_coupled3(rocket_fmu, recovery_fmu, rocket_params: dict, recovery: RecoverySettings, step_s: float = 0.05,
                 t_max_s: float = 3600.0, locate_main: bool = True) -> Coupled3Result:
    """Fly the Rocket FMU under the Recovery FMU's parachutes until landing (FMI 3.0 CS).

    rocket_params: Rocket FMU parameters by name (Float64 or String: preset).  step_s: the
    largest communication step (s); events shorten it.
    """
    if not (step_s > 0 and math.isfinite(step_s)):
        raise ConfigError(f"step_s = {step_s!r}: must be a finite number of seconds > 0")
    recovery.validated()
    rocket, chute = _Slave(Path(rocket_fmu), "rocket"), _Slave(Path(recovery_fmu), "recovery")
    try:
        r, c = rocket.fmu, chute.fmu
        for name, value in rocket_params.items():
            (r.setString if isinstance(value, str) else r.setFloat64)(rocket.vr(name), [value])
        c.setFloat64(chute.vr("drogue_cd_area", "drogue_delay", "main_cd_area", "main_altitude", "main_delay"),
                     [recovery.drogue_cd_area_m2, recovery.drogue_delay_s, recovery.main_cd_area_m2,
                      recovery.main_altitude_m, recovery.main_delay_s])
        for s in (r, c):
            s.enterInitializationMode(startTime=0.0)
            s.exitInitializationMode()
        next_c, _ = chute.event()
        rocket.event()
        out_vr = rocket.vr("altitude", "vy", "landing_time", "apogee_time")
        in_vr, area_vr, cd_vr = chute.vr("altitude", "vertical_velocity"), chute.vr("cd_area"), rocket.vr("chute_cd_area")
        times_vr = chute.vr("apogee_time", "drogue_time", "main_time")
        t, steps, early_n = 0.0, 0, 0
        alt, vy, landing, _ = r.getFloat64(out_vr)
        main_armed = recovery.main_cd_area_m2 > 0.0

        def coupled_step(t0, h):
            """Recovery samples at t0 and steps; the rocket steps with its drag area: (t_end, early)."""
            c.setFloat64(in_vr, [alt, vy])
            c.doStep(t0, h)
            r.setFloat64(cd_vr, c.getFloat64(area_vr))
            _, _, early, t_end = r.doStep(t0, h)
            return t_end, early

        while t < t_max_s and landing < 0.0:
            h = step_s
            if next_c is not None and next_c - t < h:
                h = max(next_c - t, 1e-12)
            keep_c = c.getFMUState()  # the Recovery FMU follows the rocket's time: it may need to go back
            keep_r = r.getFMUState() if locate_main and main_armed else None
            t_end, early = coupled_step(t, h)
            early_n += bool(early)
            new = r.getFloat64(out_vr)
            if keep_r is not None and new[0] < recovery.main_altitude_m <= alt and c.getFloat64(times_vr)[0] >= 0:
                # the main's altitude crossed inside the step: bisect the rocket's step to the crossing
                lo, hi = t, t_end
                while hi - lo > 1e-9:
                    mid = 0.5 * (lo + hi)
                    r.setFMUState(keep_r)
                    c.setFMUState(keep_c)
                    coupled_step(t, mid - t)
                    if r.getFloat64(out_vr)[0] < recovery.main_altitude_m:
                        hi = mid
                    else:
                        lo = mid
                r.setFMUState(keep_r)
                c.setFMUState(keep_c)
                t_end, early = coupled_step(t, hi - t)
                new = r.getFloat64(out_vr)
                main_armed = False
            if t_end < t + h:
                # the rocket returned early: the Recovery FMU again from t, to t_end, with the same sample
                c.setFMUState(keep_c)
                c.setFloat64(in_vr, [alt, vy])
                c.doStep(t, t_end - t)
            c.freeFMUState(keep_c)
            if keep_r is not None:
                r.freeFMUState(keep_r)
            alt, vy, landing, _ = new
            t = t_end
            steps += 1
            rocket.event()
            next_c, _ = chute.event()
        apogee, drogue, main = c.getFloat64(times_vr)
        return Coupled3Result(landing, apogee, drogue, main, steps, early_n)
    finally:
        rocket.close()
        chute.close()


__all__ = ["run_coupled3", "Coupled3Result"]
