"""RocketFMU entry script (pythonfmu): an adapter over rocketfmu.fmu.slaves.RocketModel.

It registers the FMI variables and hands every call to the package; no physics here.
The module name is unique (rocketfmu_rocket) so it can share a process with Recovery.
"""

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from rocketfmu.core.errors import RocketfmuError
from rocketfmu.fmu.slaves import RocketModel, RocketOutputs, RocketParameters, search_places
from rocketfmu.fmu.description import (BinaryFastPaths, GuardedAccess, RocketFileParameters,
                                       finish, read_values, rehome_bundle, report_error)
from rocketfmu.fmu.variables import (ROCKET_AIRBRAKE_INPUTS, ROCKET_ATTITUDE_OUTPUTS, ROCKET_INPUTS, ROCKET_OUTPUTS,
                                     ROCKET_PARAMETERS)

#: pythonfmu's class of each type letter of rocketfmu.fmu.variables.
_KINDS = {"r": Real, "i": Integer, "b": Boolean, "s": String}
# (name, pythonfmu class, unit, description); INPUTS: (name, unit, description), all Real.
PARAMETERS = [(name, _KINDS[t], unit, desc) for name, t, unit, desc in ROCKET_PARAMETERS]
INPUTS = list(ROCKET_INPUTS)
#: The air brakes' level (Real, unit 1): registered after the outputs, so their value references stay put.
LATE_INPUTS = list(ROCKET_AIRBRAKE_INPUTS)
#: Each output's exact meaning (frame, unit, sign): see rocketfmu.fmu.variables.ROCKET_OUTPUTS.
OUTPUTS = [(name, _KINDS[t], unit, desc) for name, t, unit, desc in ROCKET_OUTPUTS + ROCKET_ATTITUDE_OUTPUTS]


class RocketFMU(RocketFileParameters, GuardedAccess, BinaryFastPaths, Fmi2Slave):
    FMU_NAME = "RocketFMU"
    #: An FMU of one rocket ('rocketfmu fmu build --rocket'): its TOML in the resources, the default
    #: of rocket_file; and the default experiment's stop time (s).  Set in the generated script.
    PACKED_ROCKET = ""
    PACKED_NAME = ""  # that rocket's name: the preset parameter's only accepted value
    PACKED_TAIL = ("set rocket_file for another rocket file, or use the RocketFMU of 'rocketfmu fmu build' for "
                   "the presets")
    STOP_TIME = 120.0
    author = "rocketfmu"
    description = ("Multistage point-mass rocket flight (thesis model, in 3-D with the day's wind): thrust, drag, "
                   "mass, position, velocity; air brakes driven by the input airbrake_level")
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        rehome_bundle(self.resources)  # a second instance after the first's folder was deleted
        self._start_time = 0.0
        self._params = RocketParameters(rocket_file=self.PACKED_ROCKET)
        if self.PACKED_ROCKET:  # hosts that set every parameter to its start value set this one
            self._params.preset = self.PACKED_NAME
        self._out = RocketOutputs()
        self._model = None
        self.wind_speed = 0.0
        self.chute_cd_area = 0.0
        self.wind_east = 0.0
        self.wind_north = 0.0
        self.airbrake_level = 0.0
        for name, kind, _, desc in PARAMETERS:
            if name == "preset" and self.PACKED_ROCKET:
                label = self.PACKED_NAME.replace("\\", "/").replace('"', "'")
                desc = (f"This FMU flies its packed rocket {label} (rocket_file); a preset other than its name is "
                        "refused")
            self.register_variable(kind(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        description=desc, getter=self._param_getter(name),
                                        setter=self._param_setter(name)))
        for name, _, desc in INPUTS:
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        description=desc))
        for name, kind, _, desc in OUTPUTS:
            variability = Fmi2Variability.continuous if kind is Real else Fmi2Variability.discrete
            self.register_variable(kind(name, causality=Fmi2Causality.output, variability=variability,
                                        initial=Fmi2Initial.exact, description=desc, getter=self._out_getter(name)))
        for name, _, desc in LATE_INPUTS:
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        description=desc))

    def _param_getter(self, name):
        return lambda: getattr(self._params, name)

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        # The flight starts at the experiment's start time: model time = host time - startTime.
        self._start_time = float(start_time or 0.0)

    def _out_getter(self, name):
        return lambda: getattr(self._outputs(), name)

    _output_fields = RocketOutputs._fields  # the order of _current_outputs() (BinaryFastPaths)

    def _outputs(self):
        # Computed on the first read after a step, not in do_step: a host may not read every step.
        if self._out is None:
            self._out = self._model.outputs()
        return self._out

    _current_outputs = _outputs

    def get_real(self, vrs):
        if self._model is not None:  # the common case: outputs, by their index in RocketOutputs
            index = self.__dict__.get("_out_index")
            if index is None:
                fields = RocketOutputs._fields
                index = self._out_index = {vr: fields.index(v.name) for vr, v in self.vars.items()
                                           if isinstance(v, Real) and v.causality == Fmi2Causality.output}
            try:
                out = self._outputs()
                return [out[index[vr]] for vr in vrs]
            except KeyError:
                pass
        return read_values(self, Real, vrs, float, super().get_real)

    def to_xml(self, model_options=None):
        units = {n: u for n, _, u, _ in PARAMETERS + OUTPUTS if u} | {n: u for n, u, _ in INPUTS}
        # No output depends directly on an input: outputs are computed from the state and the
        # inputs in force at the last doStep (so coupling loops through RocketFMU are not algebraic).
        root = finish(super().to_xml(model_options or {}), units, stop_time=self.STOP_TIME, step_size=0.05,
                      dependencies={})
        # The dimensionless unit "1" (airbrake_level): a Unit whose BaseUnit has every exponent 0
        # (FMI 2.0 section 2.2.2); description.UNITS has only dimensioned units.
        late = {n: u for n, u, _ in LATE_INPUTS}
        defs = root.find("UnitDefinitions")
        for u in sorted(set(late.values()) - {x.get("name") for x in defs.findall("Unit")}):
            unit = Element("Unit", name=u)
            SubElement(unit, "BaseUnit")
            defs.append(unit)
        for var in root.iter("ScalarVariable"):
            if var.get("name") in late:
                var.find("Real").set("unit", late[var.get("name")])
        return root

    def exit_initialization_mode(self):
        import dataclasses
        import os

        params = self._params
        if self.PACKED_ROCKET and self.resources and params.rocket_file in ("", self.PACKED_ROCKET):
            # The packed rocket, always from the resources: a same-named file in the working
            # directory must not replace it (an empty rocket_file means it too: no preset here).
            params = dataclasses.replace(params, rocket_file=os.path.join(self.resources, self.PACKED_ROCKET))
        try:
            self._model = RocketModel(params, self._presets_dir(), self._start_time,
                                      search=search_places(self.resources))
        except RocketfmuError as exc:
            self._model = None
            report_error(self, f"RocketFMU: {exc}")
            return
        self._out = self._model.outputs()

    def do_step(self, current_time, step_size):
        # No exception may leave do_step (pythonfmu 0.7 makes it fmi2Fatal and leaves the process
        # unstable): a problem is logged and the step refused (fmi2Discard).
        if self._model is None:
            self.log("RocketFMU: doStep before a successful initialization", Fmi2Status.error,
                     category="logStatusError")
            return False
        try:
            self._model.do_step(current_time + step_size - self._start_time, self.wind_speed, self.chute_cd_area,
                                self.wind_east, self.wind_north, self.airbrake_level)
        except RocketfmuError as exc:
            self.log(f"RocketFMU: {exc}", Fmi2Status.error, category="logStatusError")
            return False
        self._out = None
        return True

    def _get_fmu_state(self):
        import dataclasses
        return {"model": self._model.get_state() if self._model else None,
                "out": self._outputs() if self._model else None,
                "inputs": (self.wind_speed, self.chute_cd_area, self.wind_east, self.wind_north,
                           self.airbrake_level),
                "params": dataclasses.asdict(self._params),
                "start_time": self._start_time}

    def _set_fmu_state(self, state):
        import dataclasses
        mine = dataclasses.asdict(self._params)
        theirs = state.get("params")
        if theirs is not None and theirs != mine:
            diff = ", ".join(f"{k} {theirs[k]!r} (here {mine.get(k)!r})" for k in theirs if theirs[k] != mine.get(k))
            report_error(self, f"RocketFMU: this FMU state was saved by an instance with other parameters: {diff}; "
                               "it is not restored")
            return
        if self._model is not None and state["model"] is not None:
            self._model.set_state(state["model"])
        self._out = state["out"]
        inputs = state["inputs"]  # a state saved before the air brakes' input: 4 values, level 0
        self.wind_speed, self.chute_cd_area, self.wind_east, self.wind_north = inputs[:4]
        self.airbrake_level = inputs[4] if len(inputs) > 4 else 0.0
