"""AirbrakeController FMU entry script (pythonfmu): an adapter over
rocketfmu.fmu.slaves.AirbrakeControllerModel, the library's air-brake controller (issue 24).

Inputs altitude and vertical_velocity (RocketFMU's altitude and vy), output airbrake_level
(RocketFMU's airbrake_level); no physics here.  The module name is unique (rocketfmu_controller)
so it can share a process with RocketFMU and Recovery.
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from rocketfmu.core.errors import RocketfmuError
from rocketfmu.fmu.slaves import AirbrakeControllerModel, ControllerParameters, search_places
from rocketfmu.fmu.description import (BinaryFastPaths, GuardedAccess, RocketFileParameters,
                                       finish, rehome_bundle, report_error)
from rocketfmu.fmu.variables import CONTROLLER_INPUTS, CONTROLLER_OUTPUTS, CONTROLLER_PARAMETERS

#: pythonfmu's class of each type letter of rocketfmu.fmu.variables.
_KINDS = {"r": Real, "i": Integer, "b": Boolean, "s": String}
PARAMETERS = [(name, _KINDS[t], unit, desc) for name, t, unit, desc in CONTROLLER_PARAMETERS]
INPUTS = list(CONTROLLER_INPUTS)
# (name, pythonfmu class, unit, description), in the order of AirbrakeControllerModel.outputs()
OUTPUTS = [(name, _KINDS[t], unit, desc) for name, t, unit, desc in CONTROLLER_OUTPUTS]
#: The outputs before initialization: closed, nothing predicted, the mode not known yet (0).
_NO_OUTPUTS = (0.0, -1.0, -1.0, 0, False)


class AirbrakeController(RocketFileParameters, GuardedAccess, BinaryFastPaths, Fmi2Slave):
    FMU_NAME = "AirbrakeController"
    #: An FMU of one rocket ('rocketfmu fmu build --rocket F'): F's TOML in the resources (the
    #: default of rocket_file), its name, and its deploy_after_burnout (the parameter's start
    #: value).  Set in the generated script.
    PACKED_ROCKET = ""
    PACKED_NAME = ""
    DEPLOY_AFTER_BURNOUT = True
    author = "rocketfmu"
    description = ("Air-brake controller (rocketfmu's built-in): from altitude and vertical velocity, the air brakes' "
                   "level. A rocket file with target_apogee_m, or the parameter target_apogee > 0: the apogee-"
                   "targeting controller (a layered quadratic-drag coast predictor solved for the level); a rocket "
                   "file with a schedule: its schedule, time-based (the inputs only detect apogee). Samples at "
                   "k / sampling_rate, rate-limited, closed before burnout, retracted at apogee")
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        rehome_bundle(self.resources)  # a second instance after the first's folder was deleted
        self._params = ControllerParameters(rocket_file=self.PACKED_ROCKET)
        if self.PACKED_ROCKET:
            self._params.preset = self.PACKED_NAME
        self._deploy_start = bool(self.DEPLOY_AFTER_BURNOUT)
        self._model = None
        self._out = _NO_OUTPUTS
        self.altitude = 0.0
        self.vertical_velocity = 0.0
        for name, kind, _, desc in PARAMETERS:
            if name == "preset" and self.PACKED_ROCKET:
                label = self.PACKED_NAME.replace("\\", "/").replace('"', "'")
                desc = f"This FMU knows its packed rocket {label} (rocket_file); a preset other than its name is refused"
            self.register_variable(kind(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        description=desc, getter=self._param_getter(name),
                                        setter=self._param_setter(name)))
        for name, _, desc in INPUTS:
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        description=desc))
        self._output_fields = [name for name, _, _, _ in OUTPUTS]  # BinaryFastPaths
        for i, (name, kind, _, desc) in enumerate(OUTPUTS):
            # The level changes only at doStep (sampled, held): discrete, as its other outputs.
            self.register_variable(kind(name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                        initial=Fmi2Initial.exact, description=desc,
                                        getter=self._out_getter(i)))

    def _param_getter(self, name):
        if name == "deploy_after_burnout":
            return lambda: self._deploy_start if self._params.deploy_after_burnout is None \
                else self._params.deploy_after_burnout
        return lambda: getattr(self._params, name)

    def _out_getter(self, i):
        return lambda: self._out[i]

    def _current_outputs(self):
        return self._out

    def to_xml(self, model_options=None):
        units = {n: u for n, _, u, _ in PARAMETERS + OUTPUTS if u} | {n: u for n, u, _ in INPUTS}
        # The level is decided in doStep from the inputs at the step's start: no direct feedthrough.
        return finish(super().to_xml(model_options or {}), units, stop_time=120.0, step_size=0.01, dependencies={})

    def exit_initialization_mode(self):
        import dataclasses
        import os

        params = self._params
        if self.PACKED_ROCKET and self.resources and params.rocket_file in ("", self.PACKED_ROCKET):
            params = dataclasses.replace(params, rocket_file=os.path.join(self.resources, self.PACKED_ROCKET))
        try:
            self._model = AirbrakeControllerModel(params, self._presets_dir(), search=search_places(self.resources))
        except RocketfmuError as exc:
            self._model = None
            report_error(self, f"AirbrakeController: {exc}")
            return
        self._out = self._model.outputs()

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        # The flight starts at the experiment's start time: the controller's times (its instants,
        # the burnout, the schedule) are from there, as the RocketFMU's model time.
        self._start_time = float(start_time or 0.0)

    def do_step(self, current_time, step_size):
        # No exception may leave do_step (pythonfmu makes it fmi2Fatal): logged, the step refused.
        if self._model is None:
            self.log("AirbrakeController: doStep before a successful initialization", Fmi2Status.error,
                     category="logStatusError")
            return False
        try:
            self._model.do_step(current_time - getattr(self, "_start_time", 0.0), self.altitude,
                                self.vertical_velocity)
        except Exception as exc:  # noqa: BLE001 - reported to the host, the step refused
            self.log(f"AirbrakeController: {exc}", Fmi2Status.error, category="logStatusError")
            return False
        while self._model.warnings:
            self.log(f"AirbrakeController: {self._model.warnings.pop(0)}", Fmi2Status.warning,
                     category="logStatusWarning")
        self._out = self._model.outputs()
        return True

    def _get_fmu_state(self):
        import dataclasses
        return {"model": self._model.get_state() if self._model else None, "out": self._out,
                "inputs": (self.altitude, self.vertical_velocity), "params": dataclasses.asdict(self._params)}

    def _set_fmu_state(self, state):
        import dataclasses
        mine = dataclasses.asdict(self._params)
        if state.get("params") not in (None, mine):
            report_error(self, "AirbrakeController: this FMU state was saved by an instance with other parameters; "
                               "it is not restored")
            return
        if self._model is not None and state["model"] is not None:
            self._model.set_state(state["model"])
        self._out = state["out"]
        self.altitude, self.vertical_velocity = state["inputs"]
