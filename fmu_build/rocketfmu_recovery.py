"""Recovery FMU entry script (pythonfmu): an adapter over rocketfmu.fmu.slaves.RecoveryModel.

Drogue after apogee (detected from the inputs), main below an altitude; it knows nothing of
the rocket's internals.
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from rocketfmu.core.errors import RocketfmuError
from rocketfmu.fmu.slaves import RecoveryModel
from rocketfmu.fmu.description import (BinaryFastPaths, GuardedAccess, finish, rehome_bundle, report_error)
from rocketfmu.flight.recovery import RecoverySettings
from rocketfmu.fmu.variables import RECOVERY_INPUTS, RECOVERY_OUTPUTS, RECOVERY_PARAMETERS

#: pythonfmu's class of each type letter of rocketfmu.fmu.variables.
_KINDS = {"r": Real, "i": Integer, "b": Boolean, "s": String}
# (name, unit, description, RecoverySettings field); INPUTS: (name, unit, description), all Real.
PARAMETERS = list(RECOVERY_PARAMETERS)
INPUTS = list(RECOVERY_INPUTS)
# (name, pythonfmu class, unit, description), in the order of _current_outputs()
OUTPUTS = [(name, _KINDS[t], unit, desc) for name, t, unit, desc in RECOVERY_OUTPUTS]


class Recovery(GuardedAccess, BinaryFastPaths, Fmi2Slave):
    FMU_NAME = "Recovery"
    #: The parameters' start values (m2, s, m).  The generic Recovery.fmu carries NDRT 2020's
    #: parachutes (the ndrt-2020 preset's [recovery]; a host sets a rocket's own, as 'rocketfmu
    #: cosim' does from the rocket file); the Recovery FMU of 'rocketfmu fmu build --rocket F'
    #: carries F's [recovery] here (set in the generated script; zeros without one: no parachute).
    PARACHUTES = {"drogue_cd_area": 0.438, "drogue_delay": 1.0, "main_cd_area": 16.05, "main_altitude": 167.64,
                  "main_delay": 1.0}
    author = "rocketfmu"
    description = "Parachute recovery: drogue after apogee, main below an altitude; outputs the drag area"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        rehome_bundle(self.resources)  # a second instance after the first's folder was deleted
        for name, value in self.PARACHUTES.items():
            setattr(self, name, float(value))
        self.altitude = 0.0
        self.vertical_velocity = 0.0
        self._model = None
        for name, _, desc, _ in PARAMETERS:
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        description=desc))
        for name, _, desc in INPUTS:
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        description=desc))
        # Each value comes from _current_outputs, which the FMU binary also fetches once per step
        # (description.output_map).
        self._output_fields = [name for name, _, _, _ in OUTPUTS]  # BinaryFastPaths
        for i, (name, kind, _, desc) in enumerate(OUTPUTS):
            variability = Fmi2Variability.continuous if kind is Real else Fmi2Variability.discrete
            self.register_variable(kind(name, causality=Fmi2Causality.output, variability=variability,
                                        initial=Fmi2Initial.exact, description=desc,
                                        getter=lambda i=i: self._current_outputs()[i]))

    def _current_outputs(self):
        """(cd_area m2, drogue_deployed, main_deployed, drogue_time s, main_time s, apogee_time s),
        the times -1 before the event."""
        if self._model is None:
            return (0.0, False, False, -1.0, -1.0, -1.0)
        st = self._model.state
        drogue, main, apogee = st.drogue_time_s, st.main_time_s, st.apogee_time_s
        return (self._model.cd_area, drogue is not None, main is not None, -1.0 if drogue is None else drogue,
                -1.0 if main is None else main, -1.0 if apogee is None else apogee)

    def to_xml(self, model_options=None):
        units = {n: u for n, u, _, _ in PARAMETERS} | {n: u for n, u, _ in INPUTS}
        units |= {n: u for n, _, u, _ in OUTPUTS if u}
        # Outputs change only in doStep (from the inputs at the step's start): no direct feedthrough.
        return finish(super().to_xml(model_options or {}), units, stop_time=120.0, step_size=0.05, dependencies={})

    def exit_initialization_mode(self):
        settings = RecoverySettings(**{field: getattr(self, name) for name, _, _, field in PARAMETERS})
        try:
            self._model = RecoveryModel(settings)
        except RocketfmuError as exc:
            self._model = None
            report_error(self, f"Recovery: {exc}")

    def do_step(self, current_time, step_size):
        if self._model is None:  # no exception may leave do_step (pythonfmu makes it fatal)
            self.log("Recovery: doStep before a successful initialization", Fmi2Status.error,
                     category="logStatusError")
            return False
        try:
            self._model.do_step(current_time, self.altitude, self.vertical_velocity)
        except Exception as exc:  # noqa: BLE001 - reported to the host, the step refused
            self.log(f"Recovery: {exc}", Fmi2Status.error, category="logStatusError")
            return False
        return True

    def _get_fmu_state(self):
        return {"model": self._model.get_state() if self._model else None,
                "inputs": (self.altitude, self.vertical_velocity)}

    def _set_fmu_state(self, state):
        if self._model is not None and state["model"] is not None:
            self._model.set_state(state["model"])
        self.altitude, self.vertical_velocity = state["inputs"]
