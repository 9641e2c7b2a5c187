"""The native FMUs' variable tables, generated C headers, modelDescription.xml and resources file.

One source, :mod:`rocketfmu.fmu.variables`: value references are sequential from 0 in the lists'
order (parameters, inputs, outputs; RocketFMU only has the parameters in NATIVE_ROCKET_PARAMETERS;
what later releases added comes after, so older value references stay put: see variables()).
The C header (``rocket_vars.h`` / ``recovery_vars.h``) gives each a ``VR_<name>`` and carries
MODEL_INTERFACE, the sha256 of the table: the binary refuses a resources file written for
another table, so a cached binary and fresh resources cannot disagree silently.
Standard library and the package only.
"""

from __future__ import annotations

import hashlib
import math
import struct
import uuid
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from .. import variables as V

#: FMU kinds: the C header's name and the resources file's ``model=`` value.
KINDS = {"rocket": ("rocket_vars.h", "RocketFMU"), "recovery": ("recovery_vars.h", "Recovery"),
         "controller": ("controller_vars.h", "AirbrakeController")}

RESOURCES_FILE = "rocketfmu-native.txt"

#: Each unit's SI base-unit exponents (FMI 2.0 BaseUnit attributes) and factor.
UNITS = {
    "m": ({"m": 1}, None),
    "s": ({"s": 1}, None),
    "kg": ({"kg": 1}, None),
    "K": ({"K": 1}, None),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, None),
    "N": ({"kg": 1, "m": 1, "s": -2}, None),
    "m/s": ({"m": 1, "s": -1}, None),
    "m/s2": ({"m": 1, "s": -2}, None),
    "kg/s": ({"kg": 1, "s": -1}, None),
    "m2": ({"m": 2}, None),
    "deg": ({"rad": 1}, math.pi / 180.0),
    "1/s": ({"s": -1}, None),
    "rad/s": ({"rad": 1, "s": -1}, None),
    "rad/s2": ({"rad": 1, "s": -2}, None),
    "1": ({}, None),  # dimensionless (the air brakes' deployment level)
    "Hz": ({"s": -1}, None),
}

LOG_CATEGORIES = [
    ("logEvents", "Deployments, phase changes and other events"),
    ("logStatusWarning", "Warnings (always logged)"),
    ("logStatusError", "Errors: refused calls and values (always logged)"),
    ("logAll", "Every message"),
]

#: The Recovery outputs' values after initialization (the C model's fresh state): their start
#: values, initial="exact".
RECOVERY_OUTPUT_STARTS = {"cd_area": 0.0, "drogue_deployed": False, "main_deployed": False, "drogue_time": -1.0,
                          "main_time": -1.0, "apogee_time": -1.0}

#: The generic Recovery FMU's parameters (m2, s, m2, m, s): NDRT 2020's parachutes, the
#: ndrt-2020 preset's [recovery], as the Python Recovery FMU's defaults (fmu_build/rocketfmu_recovery.py).
NDRT_PARACHUTES = {"drogue_cd_area": 0.438, "drogue_delay": 1.0, "main_cd_area": 16.05, "main_altitude": 167.64,
                   "main_delay": 1.0}

_TYPE_ELEMENT = {"r": "Real", "i": "Integer", "b": "Boolean", "s": "String"}

#: The RocketFMU's continuous states (Model Exchange), state_1 .. state_13: the stepper's state
#: vector with attitude (core/model.py N_STATE_ATTITUDE, rkcore.h RK_NSA) in the frame the
#: parameter ``frame`` selects, so one name means one component of either frame: (xy meaning, pp
#: meaning, unit when both frames share it, the derivative's unit).  The first 7 are the point
#: mass' (core/model.py N_STATE); the last 6, the rocket's axis and its angular velocity, are the
#: same in both frames.  Causality local; each der_state_<i> has derivative="<state_i's index>".
#:
#: Always 13, whatever the embedded rockets: the model description fixes the count, one FMU
#: embeds rockets with and without attitude (the shipped presets: ndrt-2020 and bella-lui-2020
#: have it), and one cached binary serves every build.  A rocket flown without attitude (no data
#: for it, or [simulation] attitude = false) holds states 8-13 at 0 with derivative 0: they add
#: nothing to a host integrator's error estimate, and the other 7 are the point mass' own.
ROCKET_STATES = [
    ("vx: ground velocity along the launch heading (m/s)", "speed: ground speed (m/s)", "m/s", "m/s2"),
    ("vy: vertical ground velocity, + up (m/s)", "flight-path angle above the horizontal (rad)", None, None),
    ("x: position along the launch heading (m)", "x: position along the launch heading (m)", "m", "m/s"),
    ("altitude above the pad (m)", "altitude above the pad (m)", "m", "m/s"),
    ("mass (kg)", "mass (kg)", "kg", "kg/s"),
    ("vcross: ground velocity to the right of the heading (m/s)",
     "heading angle of the ground velocity from the launch heading, + to the right (rad)", None, None),
    ("cross: position to the right of the heading (m)", "cross: position to the right of the heading (m)", "m",
     "m/s"),
] + [(text, text, unit, dunit) for text, unit, dunit in (
    ("nx: the rocket's axis (tail to nose; normalized where used), component along the launch heading",
     None, "1/s"),
    ("ny: the rocket's axis, vertical component, + up", None, "1/s"),
    ("nc: the rocket's axis, component to the right of the heading", None, "1/s"),
    ("wx: the axis' angular velocity about the launch heading (rad/s; the launch axes heading, up, right are "
     "right-handed, dn/dt = w x n)", "rad/s", "rad/s2"),
    ("wy: the axis' angular velocity about the vertical (rad/s)", "rad/s", "rad/s2"),
    ("wc: the axis' angular velocity about the axis to the right of the heading (rad/s)", "rad/s", "rad/s2"),
)]
#: The point mass' states (state_1 .. state_7): the value references of the first release.
N_POINT_MASS_STATES = 7


def _state_rows(first: int, last: int) -> list:
    """The variable rows of state_<first> .. state_<last> and their derivatives (1-based)."""
    rows = []
    for i in range(first, last + 1):
        xy, pp, u, _ = ROCKET_STATES[i - 1]
        if i <= N_POINT_MASS_STATES:
            text = f"Continuous state {i} (Model Exchange): frame xy {xy}; frame pp {pp}"
        else:
            text = (f"Continuous state {i} (Model Exchange), both frames: {xy}; 0 with derivative 0 for a rocket "
                    "flown without attitude")
        rows.append((f"state_{i}", "r", "local", u, text))
    rows += [(f"der_state_{i}", "r", "local", ROCKET_STATES[i - 1][3], f"Time derivative of state_{i}")
             for i in range(first, last + 1)]
    return rows


#: numberOfEventIndicators of each kind (rocket_model.c: liftoff, rail exit, the hold's end, apogee,
#: landing; recovery_model.c: the vertical velocity (apogee), altitude - main_altitude).
N_EVENT_INDICATORS = {"rocket": 5, "recovery": 2, "controller": 0}

#: The RocketFMU outputs that depend directly on the inputs (the winds, the drag area) besides the
#: states: those of the forces.  Outputs of events or of the segment only: OUTPUTS_DISCRETE.
#: The axis' outputs too: the angle of attack is the air's, and a point mass with thrust along the
#: air points its axis (pitch, yaw) along the air-relative velocity.
OUTPUTS_ON_INPUTS = ("acceleration", "cd", "mach", "dynamic_pressure", "specific_force", "angle_of_attack", "pitch",
                     "yaw")
OUTPUTS_DISCRETE = ("thrust", "stage", "landed", "apogee_time", "landing_time", "landing_speed")


@dataclass(frozen=True)
class Var:
    """One FMU variable: type letter r/i/b/s, causality parameter/input/output, unit or None."""

    name: str
    vr: int
    type: str
    causality: str
    unit: str | None
    description: str


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r}: must be one of {', '.join(KINDS)}")


def variables(kind: str) -> list[Var]:
    """The FMU's variables in value-reference order: parameters, inputs, outputs (the RocketFMU:
    then state_1 .. state_7 and their derivatives, the axis' outputs, state_8 .. state_13 and
    theirs)."""
    _check_kind(kind)
    rows: list[tuple[str, str, str, str | None, str]] = []
    if kind == "rocket":
        rows += [(n, t, "parameter", u, d) for n, t, u, d in V.ROCKET_PARAMETERS if n in V.NATIVE_ROCKET_PARAMETERS]
        rows += [(n, "r", "input", u, d) for n, u, d in V.ROCKET_INPUTS]
        rows += [(n, t, "output", u, d) for n, t, u, d in V.ROCKET_OUTPUTS]
        rows += _state_rows(1, N_POINT_MASS_STATES)
        # Appended after the first release's variables, so their value references stay put: the
        # axis' outputs, then the attitude's states (the state vector's order is the states')
        rows += [(n, t, "output", u, d) for n, t, u, d in V.ROCKET_ATTITUDE_OUTPUTS]
        rows += _state_rows(N_POINT_MASS_STATES + 1, len(ROCKET_STATES))
        # then the air brakes' input (issue 24), as in the Python RocketFMU
        rows += [(n, "r", "input", u, d) for n, u, d in V.ROCKET_AIRBRAKE_INPUTS]
    elif kind == "controller":
        # the Python AirbrakeController's variables but its rocket's (embedded at build time)
        rows += [(n, t, "parameter", u, d) for n, t, u, d in V.CONTROLLER_PARAMETERS
                 if n not in ("preset", "rocket_file")]
        rows += [(n, "r", "input", u, d) for n, u, d in V.CONTROLLER_INPUTS]
        rows += [(n, t, "output", u, d) for n, t, u, d in V.CONTROLLER_OUTPUTS]
    else:
        rows += [(n, "r", "parameter", u, d) for n, u, d, _ in V.RECOVERY_PARAMETERS]
        rows += [(n, "r", "input", u, d) for n, u, d in V.RECOVERY_INPUTS]
        rows += [(n, t, "output", u, d) for n, t, u, d in V.RECOVERY_OUTPUTS]
    names = [r[0] for r in rows]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"{kind}: variable names used twice: {', '.join(dup)}")
    return [Var(n, i, t, c, u, d) for i, (n, t, c, u, d) in enumerate(rows)]


def interface_hash(kind: str) -> str:
    """sha256 (hex) of the variable table as the binary sees it: kind, value references, names,
    types, causalities and units (not the descriptions: they do not reach the binary)."""
    lines = [f"rocketfmu-native {kind} 1"]
    lines += [f"{v.vr} {v.name} {v.type} {v.causality} {v.unit or '-'}" for v in variables(kind)]
    return hashlib.sha256("\n".join(lines).encode("utf-8")).hexdigest()


def header_name(kind: str) -> str:
    _check_kind(kind)
    return KINDS[kind][0]


def header_text(kind: str) -> str:
    """The generated C header: VR_<name> for each variable, N_VARS (and per causality), MODEL_INTERFACE."""
    vs = variables(kind)
    guard = f"RK_{kind.upper()}_VARS_H"
    out = [f"/* Generated by rocketfmu.fmu.native.description from rocketfmu.fmu.variables: do not edit. */",
           f"#ifndef {guard}", f"#define {guard}", ""]
    for v in vs:
        unit = f" [{v.unit}]" if v.unit else ""
        out.append(f"#define VR_{v.name} {v.vr} /* {v.causality} {_TYPE_ELEMENT[v.type]}{unit} */")
    out += ["", f"#define N_VARS {len(vs)}"]
    for c in ("parameter", "input", "output"):
        out.append(f"#define N_{c.upper()}S {sum(v.causality == c for v in vs)}")
    out += [f'#define MODEL_INTERFACE "{interface_hash(kind)}"', "", f"#endif /* {guard} */", ""]
    return "\n".join(out)


def new_guid() -> str:
    """A fresh GUID in braces, as FMI tools write them."""
    return "{" + str(uuid.uuid4()) + "}"


def hex_double(x: float) -> str:
    """x as the 16 hex digits of its IEEE-754 bits, big-endian (the resources file's doubles)."""
    return struct.pack(">d", float(x)).hex()


def _start_text(v: Var, value) -> str:
    where = f"start of {v.name}"
    if v.type == "r":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"{where} = {value!r}: must be a finite number")
        return repr(float(value))
    if v.type == "i":
        if isinstance(value, bool) or not isinstance(value, int) or not -2**31 <= value < 2**31:
            raise ValueError(f"{where} = {value!r}: must be a 32-bit integer")
        return str(value)
    if v.type == "b":
        if not isinstance(value, bool):
            raise ValueError(f"{where} = {value!r}: must be True or False")
        return "true" if value else "false"
    if not isinstance(value, str):
        raise ValueError(f"{where} = {value!r}: must be a string")
    return value


def _units_categories_experiment(kind: str, vs, stop_time_s: float, step_size_s: float) -> list[str]:
    """The model description's UnitDefinitions (the units vs use), LogCategories and
    DefaultExperiment lines: the same in FMI 2.0 and 3.0."""
    q = quoteattr
    used = sorted({v.unit for v in vs if v.unit})
    bad = [u for u in used if u not in UNITS]
    if bad:
        raise ValueError(f"{kind}: unit(s) {', '.join(bad)} have no definition in UNITS")
    lines = []
    if used:
        lines.append("  <UnitDefinitions>")
        for u in used:
            exps, factor = UNITS[u]
            attrs = " ".join(f'{k}="{e}"' for k, e in exps.items())
            if factor is not None:
                attrs += f' factor="{factor!r}"'
            lines.append(f"    <Unit name={q(u)}><BaseUnit {attrs}/></Unit>")
        lines.append("  </UnitDefinitions>")
    lines.append("  <LogCategories>")
    lines += [f"    <Category name={q(n)} description={q(d)}/>" for n, d in LOG_CATEGORIES]
    lines.append("  </LogCategories>")
    lines.append(f'  <DefaultExperiment startTime="0.0" stopTime="{float(stop_time_s)!r}"'
                 f' stepSize="{float(step_size_s)!r}"/>')
    return lines


def model_description_xml(kind: str, *, model_name: str, model_identifier: str, guid: str, description: str,
                          parameter_starts: dict, output_starts: dict | None = None, stop_time_s: float = 120.0,
                          step_size_s: float = 0.05) -> str:
    """modelDescription.xml (FMI 2.0 Co-Simulation and Model Exchange, one modelIdentifier) of a native FMU.

    parameter_starts: every parameter's start value (fixed, initial="exact").  output_starts:
    outputs whose value after initialization is known at build time (initial="exact" with that
    start); the others are initial="calculated" and listed in InitialUnknowns, with the states and
    their derivatives (local, initial="calculated").  Inputs start at 0.  Output dependencies:
    in Co-Simulation no output depends directly on an input (outputs come from the state after the
    last step); in Model Exchange the RocketFMU's outputs depend on its states, those of the forces
    (OUTPUTS_ON_INPUTS) on the inputs too; event outputs (OUTPUTS_DISCRETE) and the Recovery
    FMU's (they change only in event mode) on none.
    """
    from rocketfmu import __version__

    vs = variables(kind)
    output_starts = dict(output_starts or {})
    params = {v.name for v in vs if v.causality == "parameter"}
    outputs = {v.name for v in vs if v.causality == "output"}
    missing = sorted(params - set(parameter_starts))
    unknown = sorted(set(parameter_starts) - params) + sorted(set(output_starts) - outputs)
    if missing:
        raise ValueError(f"{kind}: no start value for the parameter(s) {', '.join(missing)}")
    if unknown:
        raise ValueError(f"{kind}: start values for unknown variable(s) {', '.join(unknown)}")
    if not (math.isfinite(stop_time_s) and stop_time_s > 0):
        raise ValueError(f"stop_time_s = {stop_time_s!r}: must be finite and > 0")
    if not (math.isfinite(step_size_s) and step_size_s > 0):
        raise ValueError(f"step_size_s = {step_size_s!r}: must be finite and > 0")

    q = quoteattr
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<fmiModelDescription fmiVersion="2.0" modelName={q(model_name)} guid={q(guid)}'
             f' description={q(description)} generationTool={q("rocketfmu " + __version__)}'
             f' version={q(__version__)} variableNamingConvention="flat"'
             f' numberOfEventIndicators="{N_EVENT_INDICATORS[kind]}">',
             f'  <ModelExchange modelIdentifier={q(model_identifier)} needsExecutionTool="false"'
             ' completedIntegratorStepNotNeeded="false" canBeInstantiatedOnlyOncePerProcess="false"'
             ' canNotUseMemoryManagementFunctions="false" canGetAndSetFMUstate="true" canSerializeFMUstate="true"'
             ' providesDirectionalDerivative="false"/>',
             f'  <CoSimulation modelIdentifier={q(model_identifier)} canHandleVariableCommunicationStepSize="true"'
             ' canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"'
             ' canInterpolateInputs="false" canBeInstantiatedOnlyOncePerProcess="false"'
             ' canNotUseMemoryManagementFunctions="false" needsExecutionTool="false" maxOutputDerivativeOrder="0"'
             ' canRunAsynchronuously="false"/>']
    lines += _units_categories_experiment(kind, vs, stop_time_s, step_size_s)
    lines.append("  <ModelVariables>")
    output_index, initial_unknowns, derivative_index = [], [], []
    index = {v.name: i for i, v in enumerate(vs, start=1)}
    for i, v in enumerate(vs, start=1):
        attrs = f"name={q(v.name)} valueReference=\"{v.vr}\" description={q(v.description)} causality=\"{v.causality}\""
        unit = f" unit={q(v.unit)}" if v.unit and v.type == "r" else ""
        if v.causality == "parameter":
            attrs += ' variability="fixed" initial="exact"'
            start = f" start={q(_start_text(v, parameter_starts[v.name]))}"
        elif v.causality == "local":  # a continuous state or its derivative (Model Exchange)
            attrs += ' variability="continuous" initial="calculated"'
            start = ""
            initial_unknowns.append(i)
            if v.name.startswith("der_"):
                start = f' derivative="{index[v.name[4:]]}"'
                derivative_index.append(i)
        elif v.causality == "input":
            attrs += ' variability="continuous"' if v.type == "r" else ' variability="discrete"'
            start = f" start={q(_start_text(v, {'r': 0.0, 'i': 0, 'b': False, 's': ''}[v.type]))}"
        else:
            attrs += ' variability="continuous"' if v.type == "r" else ' variability="discrete"'
            output_index.append(i)
            if v.name in output_starts:
                attrs += ' initial="exact"'
                start = f" start={q(_start_text(v, output_starts[v.name]))}"
            else:
                attrs += ' initial="calculated"'
                start = ""
                initial_unknowns.append(i)
        lines.append(f"    <ScalarVariable {attrs}>")
        lines.append(f"      <{_TYPE_ELEMENT[v.type]}{unit}{start}/>")
        lines.append("    </ScalarVariable>")
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    if output_index:
        lines.append("    <Outputs>")
        lines += [f'      <Unknown index="{i}" dependencies="{_output_dependencies(kind, vs[i - 1].name, vs)}"/>'
                  for i in output_index]
        lines.append("    </Outputs>")
    if derivative_index:
        # no dependencies attribute: a derivative may depend on every state and input
        lines.append("    <Derivatives>")
        lines += [f'      <Unknown index="{i}"/>' for i in derivative_index]
        lines.append("    </Derivatives>")
    if initial_unknowns:
        # No dependencies attribute: an initial value may depend on every known (the parameters).
        lines.append("    <InitialUnknowns>")
        lines += [f'      <Unknown index="{i}"/>' for i in initial_unknowns]
        lines.append("    </InitialUnknowns>")
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


_TYPE_ELEMENT3 = {"r": "Float64", "i": "Int32", "b": "Boolean", "s": "String"}


def indicator_names(kind: str) -> list[str]:
    """The FMI 3.0 event indicator variables (Float64, local): event_indicator_1 .. n, value
    references from len(variables(kind)) on (the API file serves them: RK_INDICATOR_VR0)."""
    return [f"event_indicator_{i}" for i in range(1, N_EVENT_INDICATORS[kind] + 1)]


def model_description_xml3(kind: str, *, model_name: str, model_identifier: str, instantiation_token: str,
                           description: str, parameter_starts: dict, output_starts: dict | None = None,
                           stop_time_s: float = 120.0, step_size_s: float = 0.05) -> str:
    """modelDescription.xml for FMI 3.0 (Co-Simulation and Model Exchange) of a native FMU.

    The same variables, value references, start values and dependencies as model_description_xml
    (FMI 2.0), as Float64/Int32/Boolean/String, plus the event indicators as Float64 locals
    (indicator_names), and the independent variable time after them.  ModelStructure lists by value reference: Output, ContinuousStateDerivative,
    InitialUnknown, EventIndicator.  Co-Simulation: hasEventMode and mightReturnEarlyFromDoStep
    (the step ends at an event indicator's crossing, or at a time event of the Recovery logic, when
    the host allows it); no intermediate update.
    """
    from rocketfmu import __version__

    # the checks of the start values and the unit table: shared with the FMI 2.0 description
    model_description_xml(kind, model_name=model_name, model_identifier=model_identifier, guid=instantiation_token,
                          description=description, parameter_starts=parameter_starts, output_starts=output_starts,
                          stop_time_s=stop_time_s, step_size_s=step_size_s)
    vs = variables(kind)
    output_starts = dict(output_starts or {})
    q = quoteattr
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<fmiModelDescription fmiVersion="3.0" modelName={q(model_name)}'
             f' instantiationToken={q(instantiation_token)} description={q(description)}'
             f' generationTool={q("rocketfmu " + __version__)} version={q(__version__)}'
             ' variableNamingConvention="flat">',
             f'  <ModelExchange modelIdentifier={q(model_identifier)} needsExecutionTool="false"'
             ' canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true"'
             ' providesDirectionalDerivatives="false" providesAdjointDerivatives="false"'
             ' needsCompletedIntegratorStep="true"/>',
             f'  <CoSimulation modelIdentifier={q(model_identifier)} needsExecutionTool="false"'
             ' canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true"'
             ' providesDirectionalDerivatives="false" providesAdjointDerivatives="false"'
             ' canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0"'
             ' providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="true"'
             ' canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="true"/>']
    lines += _units_categories_experiment(kind, vs, stop_time_s, step_size_s)
    lines.append("  <ModelVariables>")
    outputs, derivatives, initial_unknowns = [], [], []
    vr_of = {v.name: v.vr for v in vs}
    for v in vs:
        el = _TYPE_ELEMENT3[v.type]
        attrs = f"name={q(v.name)} valueReference=\"{v.vr}\" description={q(v.description)} causality=\"{v.causality}\""
        start = None
        if v.causality == "parameter":
            attrs += ' variability="fixed" initial="exact"'
            start = _start_text(v, parameter_starts[v.name])
        elif v.causality == "local":
            attrs += ' variability="continuous" initial="calculated"'
            initial_unknowns.append(v.vr)
            if v.name.startswith("der_"):
                attrs += f' derivative="{vr_of[v.name[4:]]}"'
                derivatives.append(v.vr)
        elif v.causality == "input":
            attrs += ' variability="continuous"' if v.type == "r" else ' variability="discrete"'
            start = _start_text(v, {'r': 0.0, 'i': 0, 'b': False, 's': ''}[v.type])
        else:
            attrs += ' variability="continuous"' if v.type == "r" else ' variability="discrete"'
            outputs.append(v)
            if v.name in output_starts:
                attrs += ' initial="exact"'
                start = _start_text(v, output_starts[v.name])
            else:
                attrs += ' initial="calculated"'
                initial_unknowns.append(v.vr)
        if v.unit and v.type == "r":
            attrs += f" unit={q(v.unit)}"
        if start is not None and v.type == "s":
            lines.append(f"    <{el} {attrs}><Start value={q(start)}/></{el}>")
        elif start is not None:
            lines.append(f"    <{el} {attrs} start={q(start)}/>")
        else:
            lines.append(f"    <{el} {attrs}/>")
    indicator_vrs = []
    for i, name in enumerate(indicator_names(kind)):
        vr = len(vs) + i
        indicator_vrs.append(vr)
        lines.append(f'    <Float64 name={q(name)} valueReference="{vr}" description='
                     f'{q(f"Event indicator {i + 1} (a crossing of 0 is a state event)")} causality="local"'
                     ' variability="continuous" initial="calculated"/>')
    # FMI 3.0 names the independent variable: time (s), after the indicators
    lines.append(f'    <Float64 name="time" valueReference="{len(vs) + len(indicator_vrs)}" description="Simulation time"'
                 ' causality="independent" variability="continuous" unit="s"/>')
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    index_to_vr = {i: v.vr for i, v in enumerate(vs, start=1)}
    for v in outputs:
        deps = _output_dependencies(kind, v.name, vs)
        deps_vr = " ".join(str(index_to_vr[int(i)]) for i in deps.split())
        lines.append(f'    <Output valueReference="{v.vr}" dependencies="{deps_vr}"/>')
    lines += [f'    <ContinuousStateDerivative valueReference="{vr}"/>' for vr in derivatives]
    lines += [f'    <InitialUnknown valueReference="{vr}"/>' for vr in initial_unknowns]
    lines += [f'    <EventIndicator valueReference="{vr}"/>' for vr in indicator_vrs]
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


def _output_dependencies(kind: str, name: str, vs: list[Var]) -> str:
    """The indices an output depends on directly in Model Exchange (see model_description_xml)."""
    if kind != "rocket" or name in OUTPUTS_DISCRETE:
        return ""
    deps = [i for i, v in enumerate(vs, start=1) if v.causality == "local" and not v.name.startswith("der_")]
    if name in OUTPUTS_ON_INPUTS:
        deps += [i for i, v in enumerate(vs, start=1) if v.causality == "input"]
    return " ".join(map(str, sorted(deps)))


def resources_text(kind: str, guid: str, extra: dict | None = None) -> str:
    """resources/rocketfmu-native.txt: guid, interface, model, then extra keys in order.

    Values: float -> hex_double (exact, locale-free), bool -> 1/0, int -> decimal, str as is.
    """
    _check_kind(kind)
    pairs = [("guid", guid), ("interface", interface_hash(kind)), ("model", KINDS[kind][1])]
    for key, value in (extra or {}).items():
        if isinstance(value, bool):
            text = "1" if value else "0"
        elif isinstance(value, float):
            text = hex_double(value)
        elif isinstance(value, int):
            text = str(value)
        elif isinstance(value, str):
            text = value
        else:
            raise ValueError(f"resources key {key}: value {value!r} must be a float, int, bool or str")
        pairs.append((key, text))
    seen = set()
    for key, text in pairs:
        if not key or "=" in key or any(ch in key for ch in "\r\n") or key.startswith("#"):
            raise ValueError(f"resources key {key!r}: must be non-empty, without '=', newlines or a leading '#'")
        if any(ch in text for ch in "\r\n\0"):
            raise ValueError(f"resources key {key}: value {text!r} must not hold a newline or NUL")
        if key in seen:
            raise ValueError(f"resources key {key} given twice")
        seen.add(key)
    head = "# rocketfmu native FMU resources: key=value; doubles as the hex of their IEEE-754 bits\n"
    return head + "".join(f"{k}={t}\n" for k, t in pairs)


#: The native AirbrakeController's outputs after initialization: the level closed, no prediction
#: yet, not retracted (its target and mode are calculated: they follow the parameters).
CONTROLLER_OUTPUT_STARTS = {"airbrake_level": 0.0, "predicted_apogee": -1.0, "retracted": False}


def controller_resources_text(guid: str, rocket_file: str, settings) -> str:
    """The native AirbrakeController's resources file: its rocket's data file (rocket=) and the rocket
    file's [airbrakes] (flight.airbrakes.AirbrakeSettings) as file.<setting> and schedule.*; the
    parameters' -1 takes them (as the Python FMU's)."""
    s = settings
    extra = {"rocket": rocket_file,
             "file.target_apogee": float(s.target_apogee_m) if s.target_apogee_m is not None else -1.0,
             "file.sampling_rate": float(s.sampling_rate_hz),
             "file.max_rate": float(s.max_rate_per_s) if s.max_rate_per_s is not None else 0.0,
             "file.sensor_noise": float(s.sensor_noise_m), "file.sensor_delay": float(s.sensor_delay_s),
             # the seed exactly, as its decimal digits (any integer >= 0: its low 64 bits, as
             # flight.airbrakes.NoiseSource takes it); none: the FMU draws one at initialization
             "file.seed": str(int(s.seed) & 0xFFFFFFFFFFFFFFFF) if s.seed is not None else "none",
             "file.deploy_after_burnout": 1.0 if s.deploy_after_burnout else 0.0,
             "schedule.n": float(len(s.schedule))}
    if len(s.schedule) > 256:
        raise ValueError(f"[airbrakes] schedule: {len(s.schedule)} points; the native controller takes at most 256")
    for i, (t, level) in enumerate(s.schedule):
        extra[f"schedule.t.{i}"] = float(t)
        extra[f"schedule.level.{i}"] = float(level)
    return resources_text("controller", guid, extra)


def recovery_resources_text(guid: str, parachutes: dict) -> str:
    """The Recovery FMU's resources file: the parameters' start values as start.<name>."""
    names = [n for n, _, _, _ in V.RECOVERY_PARAMETERS]
    missing = [n for n in names if n not in parachutes]
    unknown = [n for n in parachutes if n not in names]
    if missing or unknown:
        raise ValueError(f"parachutes: missing {missing}, unknown {unknown}; the keys are {', '.join(names)}")
    problems = []
    for n in names:
        x = parachutes[n]
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not (math.isfinite(x) and x >= 0):
            problems.append(f"{n} = {x!r} must be a finite number >= 0")
    if problems:
        raise ValueError("parachutes: " + "; ".join(problems))
    return resources_text("recovery", guid, {f"start.{n}": float(parachutes[n]) for n in names})


__all__ = ["Var", "variables", "interface_hash", "header_name", "header_text", "new_guid", "hex_double",
           "model_description_xml", "model_description_xml3", "indicator_names", "resources_text", "recovery_resources_text", "KINDS", "RESOURCES_FILE",
           "RECOVERY_OUTPUT_STARTS", "CONTROLLER_OUTPUT_STARTS", "controller_resources_text", "NDRT_PARACHUTES",
           "UNITS", "LOG_CATEGORIES", "ROCKET_STATES", "N_POINT_MASS_STATES", "N_EVENT_INDICATORS"]
