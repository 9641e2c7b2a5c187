"""Helpers of the pythonfmu slaves: modelDescription finishing, fast getters (standard library only).

pythonfmu 0.7 writes no units, outputs without an ``initial`` and "continuous" variability
on Integer/Boolean outputs, which fmpy's validation rejects, and no output dependencies (so
hosts assume every output depends directly on every input and report algebraic loops).  The
slaves call :func:`finish` from their ``to_xml`` to add UnitDefinitions, unit attributes,
output initial/variability, the log categories, the output dependencies and a
DefaultExperiment.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

# SI base-unit exponents of each unit used (FMI 2.0 BaseUnit attributes).
UNITS = {
    "m": {"m": "1"},
    "m/s": {"m": "1", "s": "-1"},
    "m/s2": {"m": "1", "s": "-2"},
    "kg": {"kg": "1"},
    "N": {"kg": "1", "m": "1", "s": "-2"},
    "Pa": {"kg": "1", "m": "-1", "s": "-2"},
    "K": {"K": "1"},
    "s": {"s": "1"},
    "m2": {"m": "2"},
    "deg": {"rad": "1", "factor": "0.017453292519943295"},
    "1": {},  # dimensionless (the air brakes' level)
    "Hz": {"s": "-1"},  # the Controller FMU's sampling rate
    "1/s": {"s": "-1"},  # its actuator's rate (level per second)
}


#: Log categories the slaves use for their messages (never an empty category: a host may
#: build a string from it, and pythonfmu passes NULL for an empty one).
LOG_CATEGORIES = {"logStatusError": "Errors: bad parameters, inputs or states",
                  "logStatusWarning": "Warnings", "logAll": "Every message"}


def finish(root: Element, units: dict[str, str], stop_time: float | None = None,
           step_size: float | None = None, dependencies: dict[str, list[str]] | None = None) -> Element:
    """Add units (name -> unit of each Real), UnitDefinitions and output attributes, in place.

    Outputs are initial="calculated" (their values at t = 0 follow from the parameters, so no
    start value can be exact).  dependencies: output name -> the inputs it depends on directly
    (no entry: none; the outputs are then functions of the state only, as in these slaves,
    whose outputs are computed from the inputs in force at the last doStep).
    """
    used = sorted({u for u in units.values()})
    defs = Element("UnitDefinitions")
    for u in used:
        unit = SubElement(defs, "Unit", name=u)
        SubElement(unit, "BaseUnit", UNITS[u])
    # FMI 2.0 order: ... LogCategories, DefaultExperiment, VendorAnnotations, ModelVariables.
    # UnitDefinitions come right after the model-type element (CoSimulation).
    children = list(root)
    cs_index = next(i for i, c in enumerate(children) if c.tag == "CoSimulation")
    root.insert(cs_index + 1, defs)
    for var in root.iter("ScalarVariable"):
        name = var.get("name")
        real = var.find("Real")
        if real is not None and name in units:
            real.set("unit", units[name])
        if var.get("causality") == "output":
            var.set("initial", "calculated")
            for typ in var:
                typ.attrib.pop("start", None)
            if real is None:
                var.set("variability", "discrete")
    if root.find("LogCategories") is None:
        cats = Element("LogCategories")
        for name, desc in LOG_CATEGORIES.items():
            SubElement(cats, "Category", name=name, description=desc)
        children = list(root)
        root.insert(next(i for i, c in enumerate(children) if c.tag == "UnitDefinitions") + 1, cats)
    index = {v.get("name"): i for i, v in enumerate(root.iter("ScalarVariable"), start=1)}
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs") if structure is not None else None
    if outputs is not None:
        names = {i: n for n, i in index.items()}
        for unknown in outputs.findall("Unknown"):
            deps = (dependencies or {}).get(names.get(int(unknown.get("index"))), [])
            unknown.set("dependencies", " ".join(str(index[d]) for d in deps))
        if structure.find("InitialUnknowns") is None:
            # FMI 2.0: outputs with initial="calculated" are initial unknowns.  Their values at the
            # start follow from the parameters, not from the inputs (so no loop at initialization).
            params = " ".join(str(i) for i, v in enumerate(root.iter("ScalarVariable"), start=1)
                              if v.get("causality") == "parameter")
            initial = SubElement(structure, "InitialUnknowns")
            for unknown in outputs.findall("Unknown"):
                SubElement(initial, "Unknown", index=unknown.get("index"), dependencies=params)
    if stop_time is not None and root.find("DefaultExperiment") is None:
        attrs = {"startTime": "0.0", "stopTime": repr(float(stop_time))}
        if step_size is not None:
            attrs["stepSize"] = repr(float(step_size))
        children = list(root)
        idx = next(i for i, c in enumerate(children) if c.tag == "ModelVariables")
        root.insert(idx, Element("DefaultExperiment", attrs))
    return root


def read_values(slave, kind, vrs, cast, fallback):
    """Values of the variables vrs, all of pythonfmu class ``kind``, through a cached
    {value reference: getter} map: hosts read outputs every communication step and the base
    class checks every variable's type on every call.  ``fallback(vrs)`` (the base method)
    answers when a reference is not of that kind; its error is reported (fmi2Error, zeros
    returned) and the instance stays usable."""
    cache = slave.__dict__.setdefault("_getter_cache", {})
    getters = cache.get(kind)
    if getters is None:
        getters = cache[kind] = {vr: v.getter for vr, v in slave.vars.items() if type(v) is kind}
    try:
        return [cast(getters[vr]()) for vr in vrs]
    except KeyError:
        pass
    try:
        return fallback(vrs)
    except Exception as exc:  # noqa: BLE001 - a host's wrong reference: an error, the instance lives on
        report_error(slave, f"{type(slave).__name__}: get_{kind.__name__.lower()}: {exc}")
        return [cast(0)] * len(vrs)


def output_map(slave, fields) -> list[tuple[int, int, int]]:
    """Each output of the slave as (value reference, index of its name in ``fields``, kind: 0 Real,
    1 Integer, 2 Boolean): the slave's ``_fmi_output_map()``.  With it and ``_fmi_output_values()``
    (the tuple of those fields now, None before initialization) the FMU's binary (fmu/loader.c)
    serves reads of outputs from one fetch per communication step, without calling Python for
    each read; any other reference is read through the slave as before."""
    from pythonfmu import Boolean, Integer, Real
    from pythonfmu.enums import Fmi2Causality

    kinds = {Real: 0, Integer: 1, Boolean: 2}
    fields = list(fields)
    return [(vr, fields.index(v.name), kinds[type(v)]) for vr, v in slave.vars.items()
            if v.causality == Fmi2Causality.output and type(v) in kinds and v.name in fields]


def input_map(slave) -> list[tuple[int, str]]:
    """Each Real input of the slave as (value reference, attribute name): the slave's
    ``_fmi_input_map()``, for inputs that are plain attributes read by do_step (pythonfmu's
    default setter).  The FMU's binary then stores a host's value there itself, as that setter
    would, without a call into the slave's set_real; other references go to set_real as before."""
    from pythonfmu import Real
    from pythonfmu.enums import Fmi2Causality

    return [(vr, v.name) for vr, v in slave.vars.items()
            if v.causality == Fmi2Causality.input and type(v) is Real and "." not in v.name]


class GuardedAccess:
    """Mixin for an entry script's slave (before pythonfmu's Fmi2Slave): its typed get and set
    through read_values and guarded_set, every refused value an error message naming FMU_NAME,
    and its FMU state as bytes (state_to_bytes).  A slave overrides what it does otherwise (the
    RocketFMU's get_real reads its outputs' tuple)."""

    #: The FMU's name in its error messages.
    FMU_NAME = "FMU"

    def get_real(self, vrs):
        from pythonfmu import Real
        return read_values(self, Real, vrs, float, super().get_real)

    def get_integer(self, vrs):
        from pythonfmu import Integer
        return read_values(self, Integer, vrs, int, super().get_integer)

    def get_boolean(self, vrs):
        from pythonfmu import Boolean
        return read_values(self, Boolean, vrs, bool, super().get_boolean)

    def get_string(self, vrs):
        from pythonfmu import String
        return read_values(self, String, vrs, str, super().get_string)

    def set_real(self, vrs, values):
        from pythonfmu import Real
        guarded_set(self, Real, vrs, values, self.FMU_NAME)

    def set_integer(self, vrs, values):
        from pythonfmu import Integer
        guarded_set(self, Integer, vrs, values, self.FMU_NAME)

    def set_boolean(self, vrs, values):
        from pythonfmu import Boolean
        guarded_set(self, Boolean, vrs, values, self.FMU_NAME)

    def set_string(self, vrs, values):
        from pythonfmu import String
        guarded_set(self, String, vrs, values, self.FMU_NAME)

    @staticmethod
    def _fmu_state_to_bytes(state):
        return state_to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(data):
        return state_from_bytes(data)


class RocketFileParameters:
    """Mixin for an entry script's slave that flies a rocket (RocketFMU, AirbrakeController): its
    presets' folder in the FMU's resources, and parameters fixed once initialized (self._model
    set), with a packed rocket's FMU (PACKED_ROCKET, PACKED_NAME) refusing another preset.
    PACKED_TAIL: what its refusal suggests instead."""

    PACKED_ROCKET = ""
    PACKED_NAME = ""
    PACKED_TAIL = "set rocket_file for another rocket file"

    def _presets_dir(self):
        # This FMU's own copy of the presets (see rocketfmu.fmu.slaves.build_rocket), under the
        # bundled package's name (fmu_build/build.py bundle_name), which is this module's.
        import os
        return os.path.join(self.resources, __name__.split(".")[0], "rocket", "presets") if self.resources else None

    def _param_setter(self, name):
        def setter(v):
            if self._model is not None:
                # Fixed parameters: the model was built from them at initialization.
                report_error(self, f"{self.FMU_NAME}: parameter {name} is fixed; it can be set only before "
                                   f"initialization (value {v!r} ignored, {getattr(self._params, name)!r} stays)")
                return
            if name == "preset" and self.PACKED_ROCKET and str(v).strip().casefold() not in (
                    self.PACKED_NAME.casefold(), type(self).__name__.casefold()):
                # This FMU flies its packed rocket; a preset would be silently ignored.
                report_error(self, f"{self.FMU_NAME}: preset = {v!r} refused: this FMU embeds rocket "
                                   f"{self.PACKED_NAME!r} (resources/{self.PACKED_ROCKET}) and flies it; "
                                   f"{self.PACKED_TAIL}")
                return
            setattr(self._params, name, v)
        return setter


class BinaryFastPaths:
    """Mixin for an entry script's slave: what the FMU binary (fmu/loader.c) asks for to read
    outputs and write Real inputs without a call into the slave per value.  The slave defines
    ``_output_fields`` (output names, in the order of the tuple ``_current_outputs()`` returns)
    and ``_current_outputs()``; ``_model`` is None before a successful initialization."""

    def _fmi_output_map(self):
        return output_map(self, self._output_fields)

    def _fmi_input_map(self):
        return input_map(self)

    def _fmi_output_values(self):
        # The binary's one fetch per step; None (before initialization): every read asks the slave.
        return self._current_outputs() if self._model is not None else None


def state_to_bytes(state) -> bytes:
    """FMU state serialization (pickle: the state holds the model's immutable records)."""
    import pickle
    return pickle.dumps(state)


def state_from_bytes(data: bytes):
    import pickle
    return pickle.loads(data)


def under_loader() -> bool:
    """True inside rocketfmu's loader.  It sets ROCKETFMU_LOADER in the process environment, read
    here from the C library: in a Python host os.environ is a copy taken before the FMU loaded."""
    import ctypes
    import os

    if os.environ.get("ROCKETFMU_LOADER"):
        return True
    try:
        libc = ctypes.CDLL(None)
        libc.getenv.restype = ctypes.c_char_p
        return bool(libc.getenv(b"ROCKETFMU_LOADER"))
    except (OSError, AttributeError):
        return False


def report_error(slave, message: str) -> None:
    """Log an error for the host (category logStatusError).  Under rocketfmu's loader (the FMU's
    binary, which sets ROCKETFMU_LOADER) that is all: the loader turns the call's status into
    fmi2Error.  Without it (pythonfmu's own binary) the error is raised, which pythonfmu reports
    as fmi2Fatal: the only failure it has."""
    from pythonfmu.enums import Fmi2Status

    slave.log(message, Fmi2Status.error, category="logStatusError")
    if not under_loader():
        from ..core.errors import RocketfmuError
        raise RocketfmuError(message)


def guarded_set(slave, kind, vrs, values, prefix: str) -> None:
    """set_real/integer/boolean/string: every refused value is an error message, never an
    exception out of the FMU (an output, a wrong type, an unknown reference, a bad value).
    The settable variables of each kind are looked up once (hosts set inputs every step)."""
    cache = slave.__dict__.setdefault("_setter_cache", {})
    setters = cache.get(kind)
    if setters is None:
        from pythonfmu import Fmi2Causality

        setters = cache[kind] = {vr: v for vr, v in slave.vars.items() if isinstance(v, kind)
                                 and v.causality != Fmi2Causality.output and v.setter is not None}
    for vr, value in zip(vrs, values):
        var = setters.get(vr)
        if var is None:
            var = slave.vars.get(vr)
            if var is None:
                report_error(slave, f"{prefix}: no variable has valueReference {vr}")
            elif not isinstance(var, kind):
                report_error(slave, f"{prefix}: {var.name} (valueReference {vr}) is not a {kind.__name__}")
            else:
                report_error(slave, f"{prefix}: {var.name} is an output; it cannot be set")
            continue
        try:
            var.setter(value)
        except Exception as exc:  # noqa: BLE001 - reported to the host
            report_error(slave, f"{prefix}: {var.name} = {value!r}: {exc}")


def rehome_bundle(resources: str | None) -> None:
    """Point the bundled package's already-imported modules at this instance's unpacked copy.

    A host that frees an instance may delete its unpacked folder; a second instance of the same
    FMU in that process finds the bundled package already imported (Python keeps modules), with
    its ``__path__`` in the deleted folder, and every module not imported yet (a weather reader,
    say) would fail to import.  Each package whose folders are gone is pointed at this
    instance's resources instead.
    """
    import importlib
    import os
    import sys

    top = __name__.split(".")[0]
    root = os.path.join(resources, top) if resources else None
    if root is None or not os.path.isdir(root):
        return
    moved = False
    for name, mod in list(sys.modules.items()):
        if name != top and not name.startswith(top + "."):
            continue
        paths = getattr(mod, "__path__", None)
        if paths is None or all(os.path.isdir(p) for p in paths):
            continue
        mod.__path__ = [os.path.join(root, *name.split(".")[1:])]
        moved = True
    if moved:
        importlib.invalidate_caches()
