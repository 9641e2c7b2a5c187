"""The controller protocol: what simulate() asks of whatever changes the inputs during a flight.

A controller sees the flight between steps and returns the inputs (winds, the added drag area)
the rocket flies from then on.  The recovery logic is one (flight.recovery.RecoveryController);
an air-brake or parachute controller of a team's own is another.  Subclass Controller and
override what you need: every hook has a default that asks nothing of the stepper.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from ..core.stepper import EventKind, FlightEvent, Inputs, Outputs


class Controller:
    """Base class of the controllers simulate() flies with.  The defaults change nothing.

    simulate() calls, after every step (or, when ``event_driven``, after every run of plain steps):

    - ``__call__(outputs, events)`` with the step's Outputs and events, or ``sample(t, altitude,
      vertical velocity, events)`` when ``needs_outputs`` is False (no Outputs are built);
    - ``deployed()`` for the event kinds (DROGUE, MAIN, ...) that happened at that state, which
      simulate records as events;

    and before every step ``next_time()`` (a time the step must end on: a delay's due time,
    a sampling instant) and ``watch_altitude_m()`` (an altitude whose crossing on the way down the
    stepper locates exactly, as it does apogee).
    """

    #: True when the inputs change only at events, at next_time() and at watch_altitude_m():
    #: simulate may then let the compiled kernel take the plain steps between in one run.
    event_driven: bool = False
    #: A time from next_time() counts as reached this close before it, s.
    due_tolerance_s: float = 0.0
    #: False: simulate calls sample() and builds no Outputs (cheaper per step).
    needs_outputs: bool = True

    def __call__(self, outputs: Outputs, events: Sequence[FlightEvent]) -> Inputs | None:
        """The inputs from this state on; None (the default) keeps the current ones."""
        return None

    def sample(self, t: float, altitude_m: float, vertical_velocity_m_s: float,
               events: Sequence[FlightEvent]) -> Inputs | None:
        """As __call__, from the time (s), altitude (m AGL) and vertical velocity (m/s) only;
        used when needs_outputs is False."""
        raise NotImplementedError(f"{type(self).__name__} sets needs_outputs = False but has no sample()")

    def next_time(self) -> float | None:
        """The next time (s) a step must end on, or None (the default)."""
        return None

    def watch_altitude_m(self) -> float | None:
        """An altitude AGL (m) whose crossing on the way down ends a step exactly, or None."""
        return None

    def deployed(self) -> Sequence[EventKind]:
        """The event kinds that happened at the last state seen (recorded by simulate); () by default."""
        return ()

    def kernel_brakes(self):
        """A compiled air-brake controller (core._kernel.BrakeController) that the kernel samples
        itself between its steps, or None (the default): simulate then ends its runs on
        next_time_besides_kernel() only.  flight.airbrakes' controllers return theirs."""
        return None

    def next_time_besides_kernel(self) -> float | None:
        """next_time() less what kernel_brakes() samples in the kernel; next_time() by default."""
        return self.next_time()


class FunctionController(Controller):
    """A plain function ``f(outputs, events) -> Inputs | None`` as a Controller."""

    def __init__(self, function: Callable[[Outputs, Sequence[FlightEvent]], Inputs | None]):
        self.function = function

    def __call__(self, outputs, events):
        return self.function(outputs, events)


def as_controller(obj) -> Controller:
    """A Controller as is; a plain callable wrapped in FunctionController; anything else refused."""
    if isinstance(obj, Controller):
        return obj
    if callable(obj):
        return FunctionController(obj)
    raise TypeError(f"controller {obj!r} is neither a rocketfmu.flight.control.Controller nor a callable")
