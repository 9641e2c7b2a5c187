"""rocketfmu: a 2-DOF multistage rocket flight model, its FMI 2.0 FMU, and flight-log telemetry.

Library entry points (SI units throughout)::

    from rocketfmu import load_preset, build_model, simulate, Settings
    cfg = load_preset("enterprise")
    result = simulate(build_model(cfg), Settings(frame="pp", method="rk4", dt_s=0.01))
    result.summary.apogee_m
"""

from .core.errors import ConfigError, DataFileError, RocketfmuError
from .core.stepper import EventKind, FlightEvent, FlightState, FlightStepper, Inputs, Outputs, Phase
from .rocket import RocketConfig, build_model, load_preset, load_rocket, preset_names
from .simulate import Settings, SimulationResult, Summary, simulate

__version__ = "0.1.0"

__all__ = [
    "ConfigError", "DataFileError", "RocketfmuError", "EventKind", "FlightEvent", "FlightState", "FlightStepper",
    "Inputs", "Outputs", "Phase", "RocketConfig", "build_model", "load_preset", "load_rocket", "preset_names",
    "Settings", "SimulationResult", "Summary", "simulate", "__version__",
]
