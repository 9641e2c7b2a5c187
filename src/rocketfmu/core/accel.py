"""Optional compiled kernel (``_kernel.c``), configured from the pure-Python sources.

The kernel computes exactly what :func:`core.model.forces`, the frame derivatives and
the tableau steps compute; constants and tableaux are handed to it from the Python
modules so there is one source of each.  It is used when it was compiled at install
and ``ROCKETFMU_PURE_PYTHON`` is not set; otherwise everything runs in pure Python
(as inside the FMU on a host without the compiled file).
"""

from __future__ import annotations

import os

from . import atmosphere as _atm
from . import model as _model
from .integrators import METHODS

FRAME_IDS = {"xy": 0, "pp": 1}
METHOD_IDS = {"euler": 0, "rk4": 1, "rk45": 2}

try:  # pragma: no cover - depends on the build
    from . import _kernel
except ImportError:  # no compiler at install time, or a host that only has the sources
    _kernel = None


def _configure() -> bool:
    if _kernel is None or os.environ.get("ROCKETFMU_PURE_PYTHON"):
        return False
    _kernel.configure(_atm.G0_M_S2, _model.EARTH_RADIUS_M, _atm.R0_GEOPOTENTIAL_M, _atm.T0_K, _model._INV_T0,
                      _model._P0_RHO, _model._A_K, _atm._TROPO_EXP, _atm._G_OVER_R, _atm._RHO_K, _model._V_HOLD,
                      [tuple(row) for row in _atm._LAYERS])
    for name, ident in METHOD_IDS.items():
        m = METHODS[name]
        _kernel.set_tableau(ident, [[float(a) for a in row] for row in m.A], [float(b) for b in m.B],
                            [float(c) for c in m.C], None if m.E is None else [float(e) for e in m.E], m.fsal)
    return True


AVAILABLE = _configure()


def kernel(params, n_state: int = _model.N_STATE):
    """A compiled Kernel for one Params (None when the kernel is not available).  n_state: the state's
    length, core.model.N_STATE (the point mass; Params.att unused) or N_STATE_ATTITUDE (with attitude:
    Params.att, None while the axis is held, else Attitude.params())."""
    return _kernel.Kernel(params, n_state) if AVAILABLE else None


def flight_model(model):
    """The compiled kernel's whole-flight Model of a FlightModel (core.blob's block), cached with the
    model; None without the kernel, or for a model with air brakes (FlightModel.airbrakes: its
    trajectory-free flight has no controller to move them; the caller flies the stepper)."""
    if getattr(model, "airbrakes", None) is not None:
        return None
    return _compiled_model(model)


def brake_model(model):
    """The compiled Model of a FlightModel with air brakes, for the built-in controller's predictor
    (Model.brake_predict, Model.brake_level_for: core/native/rkbrake.c); None without the kernel or
    without air brakes."""
    if getattr(model, "airbrakes", None) is None:
        return None
    return _compiled_model(model)


def brake_controller(*args):
    """The compiled air-brake controller (core/native/rkbrake.c through _kernel.BrakeController):
    args as flight.airbrakes.SampledAirbrakeController._make_compiled passes them; None without
    the kernel."""
    return _kernel.BrakeController(*args) if AVAILABLE else None


def _compiled_model(model):
    if not AVAILABLE:
        return None
    import weakref

    from . import blob

    hit = _MODELS.get(id(model))
    if hit is not None and hit[0]() is model:
        return hit[1]
    kern = _kernel.Model(blob.encode(model, angle_deg=0.0, heading_deg=0.0, rod_radius_m=None, rod_modulus_pa=0.0,
                                     name=""))
    key = id(model)

    def gone(ref, key=key):
        if _MODELS.get(key, (None,))[0] is ref:
            del _MODELS[key]

    try:
        _MODELS[key] = (weakref.ref(model, gone), kern)
    except TypeError:
        pass
    return kern


_MODELS: dict = {}
