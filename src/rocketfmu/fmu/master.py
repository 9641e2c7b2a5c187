"""The coupled flight: RocketFMU and Recovery.fmu (and an air-brake Controller FMU) stepped
together by an fmpy master.

Wiring: rocket ``altitude`` and ``vy`` -> recovery ``altitude`` and ``vertical_velocity``;
recovery ``cd_area`` -> rocket ``chute_cd_area``.  Each communication step the recovery
FMU reads the rocket's outputs at the step start, then the rocket steps with the drag
area the recovery FMU decided (a Gauss-Seidel order, recovery first).  With a Controller FMU
(AirbrakeController.fmu, or a team's own): rocket ``altitude`` and ``vy`` -> its ``altitude``
and ``vertical_velocity``, its ``airbrake_level`` -> the rocket's ``airbrake_level``, stepped
beside the recovery FMU before the rocket (run_coupled).

The same flight in-process: ``simulate(model, settings, recovery=RecoverySettings(...))``.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.errors import ConfigError, RocketfmuError
from ..flight.recovery import RecoverySettings
from ..rocket import RocketConfig

#: Rocket outputs the master reads every communication step (one getReal call); landing_time
#: (>= 0 once landed) spares a getBoolean call per step.
ROCKET_OUTPUTS = ("x", "altitude", "vx", "vy", "speed", "mass", "thrust", "cd", "east", "north", "landing_time")
DEFAULT_FMU_DIR = Path("out/fmu")
#: Where ``rocketfmu fmu build --native`` and ``--native`` runs put the compiled FMUs.
DEFAULT_NATIVE_FMU_DIR = Path("out/fmu-native")


class FmuError(RocketfmuError):
    """An FMU could not be built, loaded or run; names the FMU and the call."""


def fmu_build_dir() -> Path:
    """fmu_build/ of the source checkout this package runs from."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent / "fmu_build" / "build.py"
        if cand.is_file():
            return cand.parent
    raise FmuError("fmu_build/build.py not found: building the FMUs needs the rocketfmu source checkout")


def build_fmus(out_dir: str | Path = DEFAULT_FMU_DIR) -> tuple[Path, Path]:
    """Build RocketFMU.fmu, Recovery.fmu and AirbrakeController.fmu (controller_fmu_path) into
    out_dir, in a fresh interpreter (pythonfmu imports the entry scripts, and a process that imported
    them would run those instead of the bundled ones).  Returns (RocketFMU.fmu, Recovery.fmu), the pair
    every caller couples; the Controller FMU is beside them."""
    out_dir = Path(out_dir)
    script = fmu_build_dir() / "build.py"
    r = subprocess.run([sys.executable, str(script), "--out", str(out_dir)], capture_output=True, text=True)
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or ["unknown error"])[-1]
        raise FmuError(f"building the FMUs into {out_dir} failed: {last}")
    return out_dir / "RocketFMU.fmu", out_dir / "Recovery.fmu"


def controller_fmu_path(fmu_dir: str | Path = DEFAULT_FMU_DIR) -> Path:
    """Where build_fmus puts the Controller FMU: fmu_dir/AirbrakeController.fmu."""
    return Path(fmu_dir) / "AirbrakeController.fmu"


def build_rocket_fmu(rocket: str | Path, out_dir: str | Path, name: str | None = None) -> tuple[Path, ...]:
    """Build the FMUs of one rocket file into out_dir (fmu_build/build.py --rocket), in a fresh
    interpreter as build_fmus: (<Name>.fmu, <Name>Recovery.fmu, whose parameters start at the
    rocket's [recovery]), and <Name>AirbrakeController.fmu when the file has [airbrakes] (the
    Controller FMU knowing that rocket).  The build's warnings go to stderr."""
    args = [sys.executable, str(fmu_build_dir() / "build.py"), "--out", str(out_dir), "--rocket", str(rocket)]
    if name:
        args += ["--name", name]
    r = subprocess.run(args, capture_output=True, text=True)
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or ["unknown error"])[-1]
        from ..core.errors import ConfigError
        raise ConfigError(last.removeprefix("rocketfmu: error: "))
    for line in r.stderr.splitlines():
        if line.startswith("warning:"):
            print(f"rocketfmu: {line}", file=sys.stderr)
    return tuple(Path(line) for line in r.stdout.strip().splitlines() if line.endswith(".fmu"))


def model_identifier(text: str) -> str:
    """An FMI model identifier from a name: letters, digits and '_', starting with a letter."""
    import re

    parts = re.split(r"[^A-Za-z0-9]+", text)
    name = "".join(p[:1].upper() + p[1:] for p in parts if p)
    if not name or not name[0].isalpha():
        name = "Rocket" + name
    return name


def rocket_fmu_defaults(cfg: RocketConfig) -> tuple[float, dict, bool]:
    """What the FMUs of one rocket start with (both kinds, Python and native): the default
    experiment's stop time (s, past the predicted landing with its parachutes), the Recovery FMU's
    parameter start values by FMI name (m2, s, m; zeros without a [recovery] table) and whether the
    rocket has that table."""
    from ..flight.simulate import Settings, simulate
    from ..rocket import build_model

    rec = RecoverySettings(**cfg.recovery.__dict__) if cfg.recovery is not None else None
    flight = simulate(build_model(cfg), Settings(frame="pp", method="rk4", dt_s=0.01), recovery=rec)
    land = flight.summary.landing_time_s or flight.t[-1]
    chutes = rec or RecoverySettings()
    parachutes = {"drogue_cd_area": chutes.drogue_cd_area_m2, "drogue_delay": chutes.drogue_delay_s,
                  "main_cd_area": chutes.main_cd_area_m2, "main_altitude": chutes.main_altitude_m,
                  "main_delay": chutes.main_delay_s}
    return float(math.ceil(land * 1.1 + 5.0)), parachutes, rec is not None


def native_fmus_for(cfg: RocketConfig, fmu_dir: str | Path = DEFAULT_NATIVE_FMU_DIR) -> tuple[Path, ...]:
    """The native FMUs of a rocket configuration, built into fmu_dir (its launch site, day and
    weather embedded as given; the binaries come from the toolchain's cache after the first build):
    rocket and recovery, and its AirbrakeController third when it has [airbrakes]."""
    from .native.rocket_build import build_native_rocket_fmus, host_platform

    return build_native_rocket_fmus(cfg, fmu_dir, platforms=(host_platform(),))


def ensure_fmus(fmu_dir: str | Path = DEFAULT_FMU_DIR, rebuild: bool = False,
                controller: bool = False) -> tuple[Path, ...]:
    """(RocketFMU.fmu, Recovery.fmu) in fmu_dir, built there when missing (or rebuild); with
    controller, (RocketFMU.fmu, Recovery.fmu, AirbrakeController.fmu), the three built when any is
    missing (a folder built before the Controller FMU existed gets it)."""
    fmu_dir = Path(fmu_dir)
    rocket, recovery, ctl = fmu_dir / "RocketFMU.fmu", fmu_dir / "Recovery.fmu", controller_fmu_path(fmu_dir)
    if rebuild or not (rocket.is_file() and recovery.is_file() and (ctl.is_file() or not controller)):
        build_fmus(fmu_dir)
    return (rocket, recovery, ctl) if controller else (rocket, recovery)


#: sink of each live _capturing_callbacks, by the key its componentEnvironment carries
_SINKS: dict = {}
_SINK_KEYS = iter(range(1, 1 << 62))
_DISPATCH = None


def _dispatcher():
    """The one logger all our callbacks share (made once, alive for the process).  fmpy formats a
    message in C and calls the last logger given to its addLoggerProxy (one global slot), so
    each instance's own Python logger would take every instance's messages, and once freed be
    called by the next FMU that logs (fmpy's own default callbacks included): a crash.  This one
    routes each message by its componentEnvironment to its instance's sink, and the rest (fmpy's
    default callbacks, a freed instance's) to fmpy's own printLogMessage."""
    global _DISPATCH
    if _DISPATCH is None:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE, printLogMessage

        names = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}

        def log(env, instance, status, category, message):
            sink = _SINKS.get(env or 0)
            if sink is None:
                printLogMessage(env, instance, status, category, message)
                return
            text = message.decode("utf-8", "replace") if message else ""
            sink.append(f"{names.get(status, status)}: {(category or b'').decode()}: {text}")

        _DISPATCH = fmi2CallbackLoggerTYPE(log)
    return _DISPATCH


def _capturing_callbacks(sink: list):
    """fmi2CallbackFunctions whose logger appends 'status: category: message' lines to sink (kept
    referenced while the FMU lives; the sink is dropped with them)."""
    import weakref
    from ctypes import byref

    from fmpy import calloc, free
    from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions

    key = next(_SINK_KEYS)
    _SINKS[key] = sink
    cb = fmi2CallbackFunctions()
    cb.logger = _dispatcher()
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb.componentEnvironment = key
    weakref.finalize(cb, _SINKS.pop, key, None)
    try:
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(byref(cb))
    except Exception:  # older fmpy: messages arrive unformatted, which is fine for ours
        pass
    return cb


class FmuInstance:
    """One co-simulation instance of an FMU through fmpy, addressed by variable names."""

    #: The fmpy class of the instance and its log setting (fmu.me_master's MeInstance: Model Exchange).
    _LOGGING = True

    def __init__(self, path: str | Path, instance_name: str, unzip_dir: str | None = None):
        from fmpy import extract, read_model_description

        self.path = Path(path)
        if not self.path.is_file():
            raise FmuError(f"FMU {str(self.path)!r} not found (build it with 'rocketfmu fmu build')")
        self.md = read_model_description(str(self.path))
        self._check_kind()
        self._own_unzip = unzip_dir is None
        self.unzip_dir = unzip_dir or extract(str(self.path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmu = self._make(instance_name)
        self.logs: list[str] = []
        self._callbacks = _capturing_callbacks(self.logs)  # kept referenced while the FMU lives
        self.fmu.instantiate(loggingOn=self._LOGGING, callbacks=self._callbacks)

    def _check_kind(self) -> None:
        if self.md.coSimulation is None:
            raise FmuError(f"{self.path.name} is not a Co-Simulation FMU (no <CoSimulation> element)")

    def _make(self, instance_name: str):
        from fmpy.fmi2 import FMU2Slave

        return FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)

    def vr(self, name: str) -> int:
        try:
            return self.vars[name].valueReference
        except KeyError:
            raise FmuError(f"{self.path.name} has no variable {name!r}") from None

    def set(self, values: dict) -> None:
        for name, value in values.items():
            v = self.vars.get(name)
            if v is None:
                raise FmuError(f"{self.path.name} has no variable {name!r}")
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [float(value)])
            elif v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [int(value)])
            elif v.type == "Boolean":
                self.fmu.setBoolean([v.valueReference], [bool(value)])
            else:
                self.fmu.setString([v.valueReference], [str(value)])

    def initialize(self, start_time: float, params: dict) -> None:
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(params)
        try:
            self.fmu.exitInitializationMode()
        except Exception as exc:  # fmpy raises FMICallException; the FMU logged why
            self._refused = True  # fmi2Error: only fmi2FreeInstance (and reset) are allowed now
            why = next((m for m in reversed(self.logs) if "error" in m.split(":", 1)[0]), str(exc))
            raise FmuError(f"{self.path.name} rejected its parameters: {why.split(': ', 2)[-1]}") from None

    def close(self) -> None:
        """fmi2Terminate (not after a refused initialization: the FMU is then in its error state,
        which allows only fmi2FreeInstance), fmi2FreeInstance, and the unzipped folder removed."""
        try:
            if not getattr(self, "_refused", False):
                self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            if self._own_unzip:
                shutil.rmtree(self.unzip_dir, ignore_errors=True)


@dataclass(frozen=True)
class CoupledSummary:
    """Key figures of a coupled flight (SI; times in s from ignition; None where not reached)."""

    apogee_m: float
    apogee_time_s: float | None
    drogue_time_s: float | None
    main_time_s: float | None
    landing_time_s: float | None
    landing_distance_m: float | None
    landing_speed_m_s: float | None
    landing_east_m: float | None = None
    landing_north_m: float | None = None

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class CoupledResult:
    """Time series at the communication points (SI) and the summary."""

    t: np.ndarray
    series: dict
    cd_area: np.ndarray
    summary: CoupledSummary
    step_s: float
    params: dict = field(repr=False)
    #: With a Controller FMU: the air brakes' level (1) at each point, the level the step ending
    #: there flew with (0 at the start), as simulate's airbrake_level; None without one.
    airbrake_level: np.ndarray | None = None
    #: With a Controller FMU: its outputs at the end (CONTROLLER_OUTPUTS: predicted_apogee m,
    #: target m (-1: a schedule), mode 1 schedule / 2 target, retracted) and its parameters; else None.
    controller: dict | None = None


def recovery_from_config(cfg: RocketConfig, **overrides) -> RecoverySettings:
    """The rocket file's [recovery] settings with overrides (None values ignored)."""
    base = cfg.recovery or RecoverySettings()
    if not isinstance(base, RecoverySettings):
        base = RecoverySettings(**base.__dict__)
    changes = {k: v for k, v in overrides.items() if v is not None}
    out = RecoverySettings(**{**base.__dict__, **changes})
    return out.validated()


class RawReals:
    """Real variables of one FMU instance read and written through fmpy's raw fmi2 functions,
    with their ctypes arrays made once: fmpy's getReal/setReal build new arrays and lists on
    every call, which costs as much as the model's step.  ``values`` is the array (read it by
    index); a call that fails raises FmuError with the FMU's last message."""

    def __init__(self, inst: "FmuInstance", names):
        from fmpy.fmi2 import fmi2Real, fmi2ValueReference

        self.inst, self.n = inst, len(names)
        self.refs = (fmi2ValueReference * self.n)(*[inst.vr(n) for n in names])
        self.values = (fmi2Real * self.n)()
        self._get, self._set = _raw(inst, "fmi2GetReal"), _raw(inst, "fmi2SetReal")
        self._c = inst.fmu.component

    def get(self):
        """Read the variables into ``values`` and return it."""
        if (st := self._get(self._c, self.refs, self.n, self.values)) > 1:
            raise _failed(self.inst, "fmi2GetReal", st)
        return self.values

    def set(self, *values: float) -> None:
        """Write these values (one per variable, in order)."""
        v = self.values
        for i, x in enumerate(values):
            v[i] = x
        if (st := self._set(self._c, self.refs, self.n, v)) > 1:
            raise _failed(self.inst, "fmi2SetReal", st)


def raw_step(inst: "FmuInstance"):
    """``step(t, h)``: fmi2DoStep of the instance through fmpy's raw function; FmuError on a
    status above fmi2Warning."""
    fn, c = _raw(inst, "fmi2DoStep"), inst.fmu.component

    def step(t: float, h: float) -> None:
        if (st := fn(c, t, h, 1)) > 1:
            raise _failed(inst, "fmi2DoStep", st)
    return step


def _raw(inst: "FmuInstance", name: str):
    """The FMU's C function ``name`` as fmpy loaded it (argument types set), to call directly:
    fmpy's Python wrapper around each call costs as much as a 10 ms step of the model."""
    return getattr(inst.fmu.dll, name)


def _failed(inst: "FmuInstance", name: str, status: int):
    """The error of a call that returned fmi2Discard, fmi2Error or fmi2Fatal."""
    last = inst.logs[-1] if inst.logs else ""
    return FmuError(f"{inst.path.name}: {name} returned status {status}. {last}".strip())


def packed_airbrakes(rocket_fmu: str | Path, preset: str | None = None) -> str | None:
    """The name of the rocket with air brakes that a RocketFMU flies of its own (no rocket_file set),
    or None: a native FMU's rocket data of version 3 (core.blob, the [airbrakes] table embedded; of
    the preset given, or its only rocket), a Python FMU's packed rocket file with [airbrakes]."""
    import tomllib
    import zipfile

    from ..core.blob import VERSION_AIRBRAKES

    try:
        with zipfile.ZipFile(rocket_fmu) as z:
            names = [n for n in z.namelist() if n.startswith("resources/rocket/")]
            blobs = [n for n in names if n.endswith(".rkd")]
            for n in blobs:
                stem = Path(n).stem
                if len(blobs) > 1 and (preset or "").casefold() != stem.casefold():
                    continue
                if int.from_bytes(z.read(n)[8:12], "little") == VERSION_AIRBRAKES:
                    return stem
            for n in names:
                if n.count("/") == 2 and n.endswith(".toml"):
                    try:
                        doc = tomllib.loads(z.read(n).decode("utf-8"))
                    except (tomllib.TOMLDecodeError, UnicodeDecodeError):
                        continue
                    if "airbrakes" in doc:
                        return str(doc.get("name", Path(n).stem))
    except (OSError, zipfile.BadZipFile):
        return None  # the FMU's own loading reports it
    return None


def refuse_airbrakes(rocket_params: dict, rocket_fmu: str | Path | None = None) -> None:
    """ConfigError when rocket_params' rocket_file (a path as the FMU looks for it first: absolute,
    or relative to the working directory) has [airbrakes], or without a rocket_file when rocket_fmu
    flies its own rocket with air brakes (packed_airbrakes), and no Controller FMU drives the
    RocketFMU's airbrake_level input (issue 24): the brakes would fly closed, a silently wrong
    flight.  run_coupled calls it without a controller_fmu.  A file that does not load is left to
    the FMU to report."""
    path = rocket_params.get("rocket_file")
    if not path:
        name = packed_airbrakes(rocket_fmu, rocket_params.get("preset")) if rocket_fmu is not None else None
        if name is not None:
            raise ConfigError(f"{Path(rocket_fmu).name}: its rocket {name!r} has [airbrakes]; the coupled master does "
                              "not set the RocketFMU's airbrake_level input without a Controller FMU, so its brakes "
                              "would fly closed; couple AirbrakeController.fmu (rocketfmu cosim --airbrakes, "
                              "run_coupled(..., controller_fmu=...)) or drive airbrake_level from your own master")
        return
    from ..rocket import load_rocket

    try:
        cfg = load_rocket(path)
    except (RocketfmuError, OSError):
        return
    if cfg.airbrakes is not None:
        raise ConfigError(f"rocket_file = {str(path)!r}: rocket {cfg.name!r} has [airbrakes]; the coupled master does "
                          "not set the RocketFMU's airbrake_level input without a Controller FMU, so its brakes "
                          "would fly closed; couple AirbrakeController.fmu (rocketfmu cosim --airbrakes, "
                          "run_coupled(..., controller_fmu=...)), fly it in-process (rocketfmu simulate) or drive "
                          "airbrake_level from your own master")


def run_coupled(rocket_fmu: str | Path, recovery_fmu: str | Path, rocket_params: dict,
                recovery: RecoverySettings, step_s: float = 0.01, wind_speed_m_s: float = 0.0,
                t_max_s: float = 3600.0, scheme: str = "gauss-seidel", wind_east_m_s: float = 0.0,
                wind_north_m_s: float = 0.0, controller_fmu: str | Path | None = None,
                controller_params: dict | None = None) -> CoupledResult:
    """Step the FMUs with fmpy until the rocket reports ``landed``.

    scheme: 'gauss-seidel' (Recovery steps first on the rocket's outputs at t, the rocket then
    steps with Recovery's new drag area: a deployment acts in the step it is decided) or 'jacobi'
    (both step on each other's outputs at t, as parallel masters do: a deployment reaches the
    rocket one communication step later).

    controller_fmu: an air-brake Controller FMU (AirbrakeController.fmu, or a team's own with the
    same ports: inputs ``altitude`` (m AGL) and ``vertical_velocity`` (m/s, + up), output
    ``airbrake_level`` (0..1)), wired rocket ``altitude``, ``vy`` -> its inputs and its
    ``airbrake_level`` -> the rocket's ``airbrake_level``; controller_params its parameters by FMI
    name (default: the rocket's rocket_file, or preset).  Gauss-Seidel order: Recovery, then the
    Controller, each on the rocket's outputs at t (neither depends on the other), then the rocket
    with both new outputs: a level decided at t flies [t, t + step], as simulate's sample at the
    end of a step ending on t.  Jacobi: the Controller steps on the rocket's outputs at t too, and
    the rocket flies the level the Controller output before that step (decided at t - step).
    Without a controller_fmu a rocket_file with [airbrakes] is refused (refuse_airbrakes).  The
    container of fmu-manipulation-toolbox flies the same Gauss-Seidel order with its FMUs in the
    order Recovery, Controller, Rocket and '-sequential'.
    """
    if not (step_s > 0 and math.isfinite(step_s)):
        raise ConfigError(f"step {step_s!r} s must be a positive number of seconds")
    if scheme not in ("gauss-seidel", "jacobi"):
        raise ConfigError(f"scheme {scheme!r} is not one of gauss-seidel, jacobi")
    jacobi = scheme == "jacobi"
    recovery.validated()
    if controller_fmu is None:
        refuse_airbrakes(rocket_params, rocket_fmu)
    elif controller_params is None:
        controller_params = ({"rocket_file": rocket_params["rocket_file"]} if rocket_params.get("rocket_file")
                             else {"preset": rocket_params.get("preset", "enterprise")})
    rocket = FmuInstance(rocket_fmu, "rocket")
    chute = FmuInstance(recovery_fmu, "recovery")
    brain = None
    try:
        if controller_fmu is not None:
            brain = FmuInstance(controller_fmu, "controller")
        rocket.initialize(0.0, rocket_params)
        chute.initialize(0.0, {"drogue_cd_area": recovery.drogue_cd_area_m2, "drogue_delay": recovery.drogue_delay_s,
                               "main_cd_area": recovery.main_cd_area_m2, "main_altitude": recovery.main_altitude_m,
                               "main_delay": recovery.main_delay_s})
        if brain is not None:
            brain.initialize(0.0, controller_params)
            b_in, b_out = RawReals(brain, ("altitude", "vertical_velocity")), RawReals(brain, ("airbrake_level",))
            lvl_in = RawReals(rocket, ("airbrake_level",))
            b_in_vr, b_in_val, b_out_vr, b_out_val, lvl_vr = b_in.refs, b_in.values, b_out.refs, b_out.values, \
                lvl_in.refs
            b_get, b_set, b_step = (_raw(brain, n) for n in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"))
            b_c = brain.fmu.component
        # fmpy's fmi2* functions with the arrays of RawReals, called in line below: a method call
        # per FMI call would cost a tenth of the 10 ms communication step.
        out, rec_in = RawReals(rocket, ROCKET_OUTPUTS), RawReals(chute, ("altitude", "vertical_velocity"))
        area, chute_in = RawReals(chute, ("cd_area",)), RawReals(rocket, ("chute_cd_area",))
        n_out, out_vr, out_val = out.n, out.refs, out.values
        rec_in_vr, rec_in_val, area_vr, area_val, chute_in_vr = rec_in.refs, rec_in.values, area.refs, area.values, \
            chute_in.refs
        i_alt, i_vy = ROCKET_OUTPUTS.index("altitude"), ROCKET_OUTPUTS.index("vy")
        i_land = ROCKET_OUTPUTS.index("landing_time")
        rocket.fmu.setReal([rocket.vr(n) for n in ("wind_speed", "wind_east", "wind_north")],
                           [wind_speed_m_s, wind_east_m_s, wind_north_m_s])
        r_get, r_set, r_step = (_raw(rocket, n) for n in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"))
        c_get, c_set, c_step = (_raw(chute, n) for n in ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"))
        r_c, c_c = rocket.fmu.component, chute.fmu.component
        if (st := r_get(r_c, out_vr, n_out, out_val)) > 1:
            raise _failed(rocket, "fmi2GetReal", st)
        # The outputs of each step appended as raw doubles (list(out_val) costs ten times as much)
        rows = bytearray(out_val)
        areas = [0.0]
        times = [0.0]
        levels = [0.0]
        t = 0.0
        n = 0
        area_set = 0.0
        level_set = 0.0
        while t < t_max_s:
            rec_in_val[0], rec_in_val[1] = out_val[i_alt], out_val[i_vy]
            # Each status is checked in line (> 1: fmi2Discard, fmi2Error, fmi2Fatal): a wrapper
            # function per call would cost a tenth of the step.
            if (st := c_set(c_c, rec_in_vr, 2, rec_in_val)) > 1:
                raise _failed(chute, "fmi2SetReal", st)
            if jacobi and (st := c_get(c_c, area_vr, 1, area_val)) > 1:  # Recovery's output at t
                raise _failed(chute, "fmi2GetReal", st)
            if (st := c_step(c_c, t, step_s, 1)) > 1:
                raise _failed(chute, "fmi2DoStep", st)
            if not jacobi and (st := c_get(c_c, area_vr, 1, area_val)) > 1:
                raise _failed(chute, "fmi2GetReal", st)
            area = area_val[0]
            if area != area_set:  # FMI inputs keep their value: set only on change
                if (st := r_set(r_c, chute_in_vr, 1, area_val)) > 1:
                    raise _failed(rocket, "fmi2SetReal", st)
                area_set = area
            if brain is not None:
                b_in_val[0], b_in_val[1] = rec_in_val[0], rec_in_val[1]
                if (st := b_set(b_c, b_in_vr, 2, b_in_val)) > 1:
                    raise _failed(brain, "fmi2SetReal", st)
                if jacobi and (st := b_get(b_c, b_out_vr, 1, b_out_val)) > 1:  # the level output at t
                    raise _failed(brain, "fmi2GetReal", st)
                if (st := b_step(b_c, t, step_s, 1)) > 1:
                    raise _failed(brain, "fmi2DoStep", st)
                if not jacobi and (st := b_get(b_c, b_out_vr, 1, b_out_val)) > 1:
                    raise _failed(brain, "fmi2GetReal", st)
                level = b_out_val[0]
                if level != level_set:
                    if (st := r_set(r_c, lvl_vr, 1, b_out_val)) > 1:
                        raise _failed(rocket, "fmi2SetReal", st)
                    level_set = level
                levels.append(level)
            if (st := r_step(r_c, t, step_s, 1)) > 1:
                raise _failed(rocket, "fmi2DoStep", st)
            n += 1
            t = n * step_s
            if (st := r_get(r_c, out_vr, n_out, out_val)) > 1:
                raise _failed(rocket, "fmi2GetReal", st)
            rows += out_val
            areas.append(area)
            times.append(t)
            if out_val[i_land] >= 0.0:
                break
        drogue_time = chute.fmu.getReal([chute.vr("drogue_time")])[0]
        main_time = chute.fmu.getReal([chute.vr("main_time")])[0]
        apogee_time = rocket.fmu.getReal([rocket.vr("apogee_time")])[0]
        landing_time = rocket.fmu.getReal([rocket.vr("landing_time")])[0]
        apogee = rocket.fmu.getReal([rocket.vr("apogee")])[0]
        # The impact speed: once landed the speed output is 0 (the rocket at rest).
        landing_speed = rocket.fmu.getReal([rocket.vr("landing_speed")])[0]
        controller = None
        if brain is not None:
            controller = {"params": dict(controller_params)}
            for name, v in brain.vars.items():
                if v.causality == "output" and name != "airbrake_level":
                    get = {"Real": brain.fmu.getReal, "Integer": brain.fmu.getInteger,
                           "Boolean": brain.fmu.getBoolean}.get(v.type)
                    if get is not None:
                        controller[name] = get([v.valueReference])[0]
    finally:
        try:
            rocket.close()
            chute.close()
        finally:
            if brain is not None:
                brain.close()
    data = np.frombuffer(rows, dtype=float).reshape(-1, n_out)
    series = {name: data[:, i] for i, name in enumerate(ROCKET_OUTPUTS) if name != "landing_time"}
    landed = landing_time >= 0
    summary = CoupledSummary(
        apogee_m=apogee, apogee_time_s=apogee_time if apogee_time >= 0 else None,
        drogue_time_s=drogue_time if drogue_time >= 0 else None, main_time_s=main_time if main_time >= 0 else None,
        landing_time_s=landing_time if landed else None,
        landing_distance_m=float(series["x"][-1]) if landed else None,
        landing_speed_m_s=landing_speed if landed else None,
        landing_east_m=float(series["east"][-1]) if landed else None,
        landing_north_m=float(series["north"][-1]) if landed else None)
    return CoupledResult(np.array(times), series, np.array(areas), summary, step_s, dict(rocket_params),
                         np.array(levels) if brain is not None else None, controller)
