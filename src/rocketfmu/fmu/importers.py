"""The coupled flight in two other real FMI importers: libcosim (libcosimpy) and ecos (ecospy).

The same two FMUs and the same wiring as the fmpy master (rocketfmu.fmu.master): rocket altitude
and vy -> recovery altitude and vertical_velocity; recovery cd_area -> rocket chute_cd_area.
Both are optional (``pip install rocketfmu[importers]``; ecospy needs Debian's libtbb12).

Pitfalls handled here: libcosim takes times and steps in integer nanoseconds, ignores
Enumerations (our selectors are Integers), and needs its slave objects kept referenced for
as long as the execution lives.  Run each in a fresh process when the same process also
loads the FMUs in another importer (pythonfmu imports the entry script once per process).
"""

from __future__ import annotations

from pathlib import Path

from .master import CoupledSummary, FmuError
from ..flight.recovery import RecoverySettings

NS = 1_000_000_000


def _recovery_params(rec: RecoverySettings) -> dict:
    return {"drogue_cd_area": rec.drogue_cd_area_m2, "drogue_delay": rec.drogue_delay_s,
            "main_cd_area": rec.main_cd_area_m2, "main_altitude": rec.main_altitude_m,
            "main_delay": rec.main_delay_s}


def _summary(apogee, apogee_time, drogue_time, main_time, landing_time, x, speed) -> CoupledSummary:
    """speed: the rocket's landing_speed output (its impact speed, m/s)."""
    def opt(v):
        return v if v >= 0 else None
    landed = landing_time >= 0
    return CoupledSummary(apogee, opt(apogee_time), opt(drogue_time), opt(main_time), opt(landing_time),
                          x if landed else None, speed if landed else None)


def run_libcosim(rocket_fmu: str | Path, recovery_fmu: str | Path, rocket_params: dict,
                 recovery: RecoverySettings, step_s: float = 0.01, t_max_s: float = 3600.0) -> CoupledSummary:
    """The coupled flight in libcosim's fixed-step algorithm; stops at landing."""
    from .master import refuse_airbrakes

    refuse_airbrakes(rocket_params)
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)  # libcosim logs every library load at debug level
    step_ns = int(round(step_s * NS))
    execution = CosimExecution.from_step_size(step_size=step_ns)
    slaves = [CosimLocalSlave(fmu_path=str(rocket_fmu), instance_name="rocket"),
              CosimLocalSlave(fmu_path=str(recovery_fmu), instance_name="recovery")]  # kept referenced
    r = execution.add_local_slave(local_slave=slaves[0])
    c = execution.add_local_slave(local_slave=slaves[1])
    if r < 0 or c < 0:
        raise FmuError("libcosim could not load the FMUs")

    def refs(index):
        return {v.name.decode(): v for v in execution.slave_variables(slave_index=index)}

    rv, cv = refs(r), refs(c)
    for name, value in rocket_params.items():
        v = rv[name]
        if v.type == CosimVariableType.REAL.value:
            execution.real_initial_value(r, v.reference, float(value))
        elif v.type == CosimVariableType.INTEGER.value:
            execution.integer_initial_value(r, v.reference, int(value))
        elif v.type == CosimVariableType.BOOLEAN.value:
            execution.boolean_initial_value(r, v.reference, bool(value))
        else:
            execution.string_initial_value(r, v.reference, str(value))
    for name, value in _recovery_params(recovery).items():
        execution.real_initial_value(c, cv[name].reference, float(value))
    execution.connect_real_variables(r, rv["altitude"].reference, c, cv["altitude"].reference)
    execution.connect_real_variables(r, rv["vy"].reference, c, cv["vertical_velocity"].reference)
    execution.connect_real_variables(c, cv["cd_area"].reference, r, rv["chute_cd_area"].reference)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    names = ["apogee", "apogee_time", "landing_time", "x", "landing_speed"]  # speed is 0 once landed
    vrs = [rv[n].reference for n in names]
    n_steps = int(t_max_s / step_s)
    chunk = 100
    done = 0
    values = None
    while done < n_steps:
        execution.step(step_count=chunk)
        done += chunk
        values = observer.last_real_values(slave_index=r, variable_references=vrs)
        if values[2] >= 0:
            break
    drogue, main = observer.last_real_values(slave_index=c, variable_references=[cv["drogue_time"].reference,
                                                                                  cv["main_time"].reference])
    return _summary(values[0], values[1], drogue, main, values[2], values[3], values[4])


def run_ecos(rocket_fmu: str | Path, recovery_fmu: str | Path, rocket_params: dict,
             recovery: RecoverySettings, step_s: float = 0.01, t_max_s: float = 3600.0) -> CoupledSummary:
    """The coupled flight in ecos (ecospy); stops at landing."""
    from .master import refuse_airbrakes

    refuse_airbrakes(rocket_params)
    from ecospy import EcosSimulation, EcosSimulationStructure

    with EcosSimulationStructure() as ss:
        ss.add_model("rocket", str(rocket_fmu))
        ss.add_model("recovery", str(recovery_fmu))
        ss.make_real_connection("rocket::altitude", "recovery::altitude")
        ss.make_real_connection("rocket::vy", "recovery::vertical_velocity")
        ss.make_real_connection("recovery::cd_area", "rocket::chute_cd_area")
        params = {f"rocket::{k}": v for k, v in rocket_params.items()}
        params |= {f"recovery::{k}": float(v) for k, v in _recovery_params(recovery).items()}
        ss.add_parameter_set("initial", params)
        with EcosSimulation(structure=ss, step_size=step_s) as sim:
            sim.init(parameter_set="initial")
            n_steps = int(t_max_s / step_s)
            done = 0
            while done < n_steps:
                sim.step(100)
                done += 100
                if sim.get_real("rocket::landing_time") >= 0:
                    break
            out = [sim.get_real(f"rocket::{n}") for n in ("apogee", "apogee_time")]
            out += [sim.get_real(f"recovery::{n}") for n in ("drogue_time", "main_time")]
            out += [sim.get_real(f"rocket::{n}") for n in ("landing_time", "x", "landing_speed")]
            sim.terminate()
    return _summary(*out)
