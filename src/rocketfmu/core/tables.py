"""Piecewise-linear tables: drag profiles (Cd against Mach) and thrust curves.

Standard library only.  The thesis (Interp.m, DragCoefficient.m) samples its tables
on a grid of the time step and takes the value *below* the current Mach number, which
makes Cd depend on the time step; here the tables are interpolated linearly and
exactly, as the thesis text (section 2.4) says it intends.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass


@dataclass(frozen=True)
class Table1D:
    """y(x) by linear interpolation between strictly increasing knots, held constant past the ends."""

    x: tuple[float, ...]
    y: tuple[float, ...]

    def __post_init__(self):
        if len(self.x) != len(self.y) or not self.x:
            raise ValueError(f"table needs as many x as y values and at least one: {len(self.x)} x, {len(self.y)} y")
        for a, b in zip(self.x, self.x[1:]):
            if not b > a:
                raise ValueError(f"table x values must increase strictly: {a} then {b}")

    def __call__(self, x: float) -> float:
        return _interp(self.x, self.y, x)


def _interp(xs, ys, x: float) -> float:
    """ys(x), linear between the knots xs, held constant past the ends."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = bisect_right(xs, x)
    x0 = xs[i - 1]
    y0 = ys[i - 1]
    return y0 + (ys[i] - y0) * (x - x0) / (xs[i] - x0)


@dataclass(frozen=True)
class Table2D:
    """Cd against Mach (x) at a few altitudes above the pad (z, m AGL), one row of y per
    altitude over the same x knots: linear in x within each row, then linear in z between the
    two rows about the altitude; held constant past every end.  A drag table from geometry
    (rocketfmu.aero) takes the Reynolds numbers of each altitude's air."""

    x: tuple[float, ...]
    z: tuple[float, ...]
    rows: tuple[tuple[float, ...], ...]

    def __post_init__(self):
        if not self.x or not self.z or len(self.rows) != len(self.z) or any(len(r) != len(self.x) for r in self.rows):
            raise ValueError(f"2-D table needs one row of {len(self.x)} values per altitude: {len(self.z)} "
                             f"altitudes, rows of {[len(r) for r in self.rows]}")
        for xs in (self.x, self.z):
            for a, b in zip(xs, xs[1:]):
                if not b > a:
                    raise ValueError(f"table knots must increase strictly: {a} then {b}")

    @property
    def y(self) -> tuple[float, ...]:
        """The rows concatenated (the core's layout: row r, knot j at r * len(x) + j)."""
        return tuple(v for r in self.rows for v in r)

    def __call__(self, x: float, z: float = 0.0) -> float:
        zs = self.z
        if z <= zs[0] or len(zs) == 1:
            return _interp(self.x, self.rows[0], x)
        if z >= zs[-1]:
            return _interp(self.x, self.rows[-1], x)
        i = bisect_right(zs, z)
        lo, hi = _interp(self.x, self.rows[i - 1], x), _interp(self.x, self.rows[i], x)
        return lo + (hi - lo) * (z - zs[i - 1]) / (zs[i] - zs[i - 1])


@dataclass(frozen=True)
class ThrustCurve:
    """Thrust (N) against time since ignition (s); zero before the first and after the last knot.

    A curve whose first knot is after t = 0 starts from (0, 0), as RASP .eng files
    imply.  ``impulse_at(t)`` is the exact integral of the piecewise-linear thrust,
    used to burn propellant in proportion to delivered impulse.
    """

    t: tuple[float, ...]
    thrust: tuple[float, ...]

    def __post_init__(self):
        if len(self.t) != len(self.thrust) or len(self.t) < 2:
            raise ValueError("a thrust curve needs at least two (time, thrust) points")
        for a, b in zip(self.t, self.t[1:]):
            if not b > a:
                raise ValueError(f"thrust curve times must increase strictly: {a} then {b}")
        if self.t[0] < 0.0:
            raise ValueError(f"thrust curve starts at negative time {self.t[0]} s")
        if any(f < 0.0 for f in self.thrust):
            raise ValueError("thrust curve has a negative thrust value")
        cum = [0.0]
        for i in range(1, len(self.t)):
            cum.append(cum[-1] + 0.5 * (self.thrust[i] + self.thrust[i - 1]) * (self.t[i] - self.t[i - 1]))
        object.__setattr__(self, "_cumulative", tuple(cum))

    @classmethod
    def from_points(cls, points) -> "ThrustCurve":
        pts = [(float(a), float(b)) for a, b in points]
        if pts and pts[0][0] > 0.0:
            pts.insert(0, (0.0, 0.0))
        return cls(tuple(p[0] for p in pts), tuple(p[1] for p in pts))

    @classmethod
    def constant(cls, thrust_n: float, burn_time_s: float) -> "ThrustCurve":
        """Average thrust held for the burn time (thesis Thrust.m); burns propellant at a constant rate (eq. 3.6)."""
        return cls((0.0, float(burn_time_s)), (float(thrust_n), float(thrust_n)))

    @property
    def burn_time_s(self) -> float:
        return self.t[-1]

    @property
    def total_impulse_ns(self) -> float:
        return self._cumulative[-1]

    @property
    def average_thrust_n(self) -> float:
        return self._cumulative[-1] / (self.t[-1] - self.t[0])

    def __call__(self, tau: float) -> float:
        ts = self.t
        if tau < ts[0] or tau > ts[-1]:
            return 0.0
        i = bisect_right(ts, tau)
        if i >= len(ts):
            return self.thrust[-1]
        t0 = ts[i - 1]
        f0 = self.thrust[i - 1]
        return f0 + (self.thrust[i] - f0) * (tau - t0) / (ts[i] - t0)

    def impulse_at(self, tau: float) -> float:
        """Impulse delivered from ignition to tau seconds after it, N s."""
        ts = self.t
        if tau <= ts[0]:
            return 0.0
        if tau >= ts[-1]:
            return self._cumulative[-1]
        i = bisect_right(ts, tau)
        t0 = ts[i - 1]
        f0 = self.thrust[i - 1]
        f = f0 + (self.thrust[i] - f0) * (tau - t0) / (ts[i] - t0)
        return self._cumulative[i - 1] + 0.5 * (f0 + f) * (tau - t0)

    def cut(self, burn_time_s: float) -> "ThrustCurve":
        """The curve up to burn_time_s (s since ignition), thrust zero after: RocketPy's burn_time.
        The cut ends on the curve's value there, so the impulse is the integral up to the cut."""
        if not self.t[0] < burn_time_s <= self.t[-1]:
            raise ValueError(f"cut at {burn_time_s} s is outside the curve's {self.t[0]}..{self.t[-1]} s")
        keep = [(a, b) for a, b in zip(self.t, self.thrust) if a < burn_time_s]
        keep.append((burn_time_s, self(burn_time_s)))
        return ThrustCurve(tuple(p[0] for p in keep), tuple(p[1] for p in keep))

    def scaled(self, factor: float) -> "ThrustCurve":
        return ThrustCurve(self.t, tuple(f * factor for f in self.thrust))


# Drag profiles of the thesis, tables 2.1-2.4 and the appendix functions NoFins.m,
# SmallFins.m, LargeFins.m, DeltaFins.m.  Where text and code disagree:
# - no fins: Table 2.1 has Mach 0, 0.4, 0.6, 0.8, 1, ...; NoFins.m has 0, 0.6, 0.8, 0.9, 1, ...,
#   which is the small-fins Mach row pasted verbatim.  Table 2.1 is kept: its Cd row (dip
#   to 0.30 then rise) belongs to a 0.4 break, as in tables 2.3 and 2.4.
# - small fins: Table 2.2 lists Mach 3.96 twice (not increasing, so not a table); SmallFins.m
#   has 2.96 in that place, like every other profile.  The code is kept.
DRAG_PROFILES: dict[str, Table1D] = {
    "no-fins": Table1D(
        (0.0, 0.4, 0.6, 0.8, 1.0, 1.03, 2.29, 2.96, 3.96, 4.65),
        (0.33, 0.3, 0.38, 0.42, 0.57, 0.66, 0.44, 0.34, 0.27, 0.24),
    ),
    "small-fins": Table1D(
        (0.0, 0.6, 0.8, 0.9, 1.0, 1.03, 2.29, 2.96, 3.96, 4.65),
        (0.55, 0.5, 0.59, 0.7, 1.15, 1.15, 0.55, 0.44, 0.34, 0.31),
    ),
    "large-fins": Table1D(
        (0.0, 0.4, 0.6, 0.8, 0.9, 0.95, 1.0, 2.0, 2.29, 2.36, 2.86, 2.96, 3.96, 4.65),
        (0.5, 0.47, 0.58, 0.6, 0.75, 0.8, 1.2, 1.37, 0.62, 0.75, 0.68, 0.47, 0.36, 0.32),
    ),
    "delta-fins": Table1D(
        (0.0, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 2.29, 2.96, 3.96, 4.65),
        (0.47, 0.45, 0.46, 0.48, 0.5, 0.53, 0.62, 1.06, 0.99, 0.95, 0.83, 0.68, 0.57, 0.53),
    ),
}
