"""A small Model Exchange master: the native RocketFMU and Recovery FMUs coupled, integrated by
fmpy's CVode (fmpy.sundials) through fmpy's low-level FMU2Model.

fmpy's simulate_fmu integrates one ME FMU; coupling two needs a master that integrates the
rocket's states with the event indicators of both and settles each event instant across them.
Wiring as rocketfmu.fmu.master.run_coupled (the Co-Simulation master): rocket ``altitude`` and
``vy`` -> recovery ``altitude`` and ``vertical_velocity``; recovery ``cd_area`` -> rocket
``chute_cd_area``.  The Recovery FMU has no states: its outputs change only in event mode, so
between events the rocket integrates with a constant drag area, and a parachute opens at its time
event exactly (not at the next communication point, as in CS).

Each event instant: both FMUs in event mode, fmi2NewDiscreteStates on each with the exchanged
values propagated, repeated until they stop changing (a fixed point, at most 10 rounds).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np

from ..core.errors import ConfigError
from .master import CoupledSummary, FmuError, FmuInstance

__all__ = ["run_coupled_me", "MeInstance"]


class MeInstance(FmuInstance):
    """One Model Exchange instance of an FMU through fmpy's FMU2Model, addressed by names."""

    _LOGGING = False

    def __init__(self, path: str | Path, instance_name: str):
        super().__init__(path, instance_name)
        self.nx = self.md.numberOfContinuousStates
        self.nz = self.md.numberOfEventIndicators

    def _check_kind(self) -> None:
        if self.md.modelExchange is None:
            raise FmuError(f"{self.path.name} is not a Model Exchange FMU (no <ModelExchange> element)")

    def _make(self, instance_name: str):
        from fmpy.fmi2 import FMU2Model

        return FMU2Model(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                         modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=instance_name)

    def get(self, name: str) -> float:
        return self.fmu.getReal([self.vr(name)])[0]

    def close(self) -> None:
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self.unzip_dir, ignore_errors=True)


class _NoInput:
    """fmpy's CVodeSolver applies host inputs in its root function: there are none here."""

    def apply(self, *args, **kwargs):
        return None


def run_coupled_me(rocket_fmu: str | Path, recovery_fmu: str | Path, rocket_params: dict, recovery,
                   relative_tolerance: float = 1e-8, t_max_s: float = 3600.0, max_step_s: float = 1.0,
                   wind_speed_m_s: float = 0.0, wind_east_m_s: float = 0.0,
                   wind_north_m_s: float = 0.0) -> tuple[CoupledSummary, dict]:
    """Fly the coupled Rocket + Recovery ME FMUs until the rocket terminates (landing) or t_max_s.

    recovery: RecoverySettings (its five numbers become the Recovery FMU's parameters).
    max_step_s: CVode's largest step and the interval of fmi2CompletedIntegratorStep calls (s).
    Returns (the summary, {"events": number of event instants, "rhs": derivative evaluations}).
    """
    from ctypes import POINTER, c_double

    from fmpy.sundials import CVodeSolver

    for name, v in (("relative_tolerance", relative_tolerance), ("t_max_s", t_max_s), ("max_step_s", max_step_s)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigError(f"{name} = {v!r}: must be a finite number > 0")
    recovery.validated()
    rocket = MeInstance(rocket_fmu, "rocket")
    chute = MeInstance(recovery_fmu, "recovery")
    stats = {"events": 0, "rhs": 0}
    try:
        rocket.initialize(0.0, rocket_params)
        chute.initialize(0.0, {"drogue_cd_area": recovery.drogue_cd_area_m2, "drogue_delay": recovery.drogue_delay_s,
                               "main_cd_area": recovery.main_cd_area_m2, "main_altitude": recovery.main_altitude_m,
                               "main_delay": recovery.main_delay_s})
        r, c = rocket.fmu, chute.fmu
        r.setReal([rocket.vr(n) for n in ("wind_speed", "wind_east", "wind_north")],
                  [wind_speed_m_s, wind_east_m_s, wind_north_m_s])
        out_vr = [rocket.vr("altitude"), rocket.vr("vy")]
        rec_in_vr = [chute.vr("altitude"), chute.vr("vertical_velocity")]
        area_vr, chute_in_vr = [chute.vr("cd_area")], [rocket.vr("chute_cd_area")]
        nx, nzr, nzc = rocket.nx, rocket.nz, chute.nz

        def to_recovery():
            c.setReal(rec_in_vr, r.getReal(out_vr))

        def settle(t: float):
            """The event instant t across both FMUs: (terminate, next event time or inf)."""
            stats["events"] += 1
            r.setTime(t)
            c.setTime(t)
            nxt_r = nxt_c = math.inf
            area = None
            for _ in range(10):
                res = r.newDiscreteStates()
                term = bool(res[1])
                nxt_r = res[5] if res[4] else math.inf
                to_recovery()
                res = c.newDiscreteStates()
                nxt_c = res[5] if res[4] else math.inf
                new_area = c.getReal(area_vr)[0]
                if new_area == area:
                    break
                area = new_area
                r.setReal(chute_in_vr, [area])
                if term:
                    break
            return term, min(nxt_r, nxt_c)

        term, t_event = settle(0.0)
        r.enterContinuousTimeMode()
        c.enterContinuousTimeMode()

        r_time = [0.0]
        zc = np.zeros(nzc)
        zc_ptr = zc.ctypes.data_as(POINTER(c_double))

        def set_time_both(t):
            r_time[0] = t
            r.setTime(t)

        def get_dx(p, n):
            stats["rhs"] += 1
            r.getDerivatives(p, n)

        def get_z(p, n):
            # the rocket's indicators, then the recovery's on the rocket's outputs at (t, x)
            r.getEventIndicators(p, nzr)
            c.setTime(r_time[0])
            to_recovery()
            c.getEventIndicators(zc_ptr, nzc)
            np.ctypeslib.as_array(p, (n,))[nzr:] = zc

        solver = CVodeSolver(nx=nx, nz=nzr + nzc,
                             get_x=r.getContinuousStates, set_x=r.setContinuousStates, get_dx=get_dx, get_z=get_z,
                             get_nominals=r.getNominalsOfContinuousStates,
                             set_time=set_time_both, input=_NoInput(), startTime=0.0, maxStep=max_step_s,
                             relativeTolerance=relative_tolerance, maxNumSteps=100000)
        t = 0.0
        while not term and t < t_max_s:
            t_next = min(t + max_step_s, t_event, t_max_s)
            state_event, _, t = solver.step(t, t_next)
            set_time_both(t)
            c.setTime(t)
            to_recovery()
            step_r, term_r = r.completedIntegratorStep()
            step_c, _ = c.completedIntegratorStep()
            if term_r:
                break
            time_event = math.isfinite(t_event) and t >= t_event - 1e-12 * max(1.0, abs(t_event))
            if state_event or time_event or step_r or step_c:
                r.enterEventMode()
                c.enterEventMode()
                term, t_event = settle(t)
                if term:
                    break
                r.enterContinuousTimeMode()
                c.enterContinuousTimeMode()
                solver.reset(t)
        apogee_time, landing_time = rocket.get("apogee_time"), rocket.get("landing_time")
        drogue_time, main_time = chute.get("drogue_time"), chute.get("main_time")
        landed = landing_time >= 0
        summary = CoupledSummary(
            apogee_m=rocket.get("apogee"), apogee_time_s=apogee_time if apogee_time >= 0 else None,
            drogue_time_s=drogue_time if drogue_time >= 0 else None, main_time_s=main_time if main_time >= 0 else None,
            landing_time_s=landing_time if landed else None,
            landing_distance_m=rocket.get("x") if landed else None,
            landing_speed_m_s=rocket.get("landing_speed") if landed else None,
            landing_east_m=rocket.get("east") if landed else None,
            landing_north_m=rocket.get("north") if landed else None)
        del solver
    finally:
        rocket.close()
        chute.close()
    return summary, stats
