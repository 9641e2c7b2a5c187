"""rocketfmu: a 2-DOF multistage rocket flight model, its FMI 2.0 FMU, and flight-log telemetry.

Library entry points (SI units throughout)::

    from rocketfmu import load_preset, build_model, simulate, Settings
    cfg = load_preset("enterprise")
    result = simulate(build_model(cfg), Settings(frame="pp", method="rk4", dt_s=0.01))
    result.summary.apogee_m

Names are imported lazily, so that ``import rocketfmu.core`` (the stepping core, which the
FMU carries to hosts without numpy) does not import numpy.
"""

from importlib import import_module

__version__ = "0.1.0"

_EXPORTS = {
    "ConfigError": "core.errors", "DataFileError": "core.errors", "RocketfmuError": "core.errors",
    "EventKind": "core.stepper", "FlightEvent": "core.stepper", "FlightState": "core.stepper",
    "FlightStepper": "core.stepper", "Inputs": "core.stepper", "Outputs": "core.stepper", "Phase": "core.stepper",
    "RocketConfig": "rocket", "build_model": "rocket", "load_preset": "rocket", "load_rocket": "rocket",
    "preset_names": "rocket",
    "Settings": "simulate", "SimulationResult": "simulate", "Summary": "simulate", "simulate": "simulate",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'rocketfmu' has no attribute {name!r}")
    mod = import_module(f".{module}", __name__)
    value = getattr(mod, name)
    globals()[name] = value
    # Importing rocketfmu.simulate binds the package attribute 'simulate' to the module; the
    # exported name is the function of that module.
    leaf = module.rsplit(".", 1)[-1]
    if leaf in _EXPORTS and _EXPORTS[leaf] == module:
        globals()[leaf] = getattr(mod, leaf)
    return value


def __dir__():
    return __all__
