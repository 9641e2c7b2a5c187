"""A rocket's outer shape and mass layout: small typed records, SI, positions from the nose tip.

Pure data and geometry (areas, volumes, wetted areas); no I/O.  The nose profiles follow
OpenRocket's definitions (Niskanen 2009, section 3.1.2 and appendix): radius r(x) along the
length L of a nose of base radius R.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

NOSE_SHAPES = ("conical", "ogive", "elliptical", "power", "parabolic", "haack")
#: Aliases users write: a tangent ogive is the ogive of shape parameter 1; von Karman is the
#: Haack series of parameter 0, LV-Haack of 1/3.
NOSE_ALIASES = {"tangent-ogive": ("ogive", 1.0), "tangent ogive": ("ogive", 1.0), "von-karman": ("haack", 0.0),
                "von karman": ("haack", 0.0), "vonkarman": ("haack", 0.0), "lv-haack": ("haack", 1.0 / 3.0),
                "ellipsoid": ("elliptical", None), "cone": ("conical", None)}
CROSS_SECTIONS = ("square", "rounded", "airfoil")
#: Surface roughness of OpenRocket's finishes, m (its Finish enum).
FINISH_ROUGHNESS_M = {"rough": 500e-6, "unfinished": 150e-6, "normal": 60e-6, "smooth": 20e-6,
                      "polished": 2e-6, "mirror": 0.0}


def nose_radius(shape: str, x: float, length: float, radius: float, param: float = 0.0) -> float:
    """Radius (m) at distance x (m) behind the tip of a nose of the given length and base radius.

    conical: R x/L; ogive (param 0..1: 0 a cone, 1 a tangent ogive): the secant-ogive family of
    OpenRocket; elliptical: R sqrt(1 - (1 - x/L)^2); power: R (x/L)^param; parabolic (param 0..1):
    R (x/L) (2 - param x/L) / (2 - param); haack (param 0 von Karman, 1/3 LV): Sears-Haack
    series, R sqrt(theta - sin(2 theta)/2 + param sin^3 theta) / sqrt(pi) with theta = acos(1 - 2 x/L).
    """
    if x <= 0.0:
        return 0.0
    if x >= length:
        return radius
    u = x / length
    if shape == "conical":
        return radius * u
    if shape == "ogive":
        if param < 0.001:
            return radius * u
        # A circular arc through the tip and the base (OpenRocket's ogive family): of radius rho,
        # centred at (L/param, -y0); tangent to the body at the base when param = 1.
        rho = math.sqrt((length ** 2 + radius ** 2) * (((2 - param) * length) ** 2 + (param * radius) ** 2)
                        / (4 * (param * radius) ** 2))
        lc = length / param
        y0 = math.sqrt(max(0.0, rho * rho - lc * lc))
        return max(0.0, min(radius, math.sqrt(max(0.0, rho * rho - (lc - x) ** 2)) - y0))
    if shape == "elliptical":
        return radius * math.sqrt(max(0.0, 1.0 - (1.0 - u) ** 2))
    if shape == "power":
        return radius * u ** max(param, 1e-6)
    if shape == "parabolic":
        return radius * u * (2.0 - param * u) / (2.0 - param)
    if shape == "haack":
        theta = math.acos(1.0 - 2.0 * u)
        return radius * math.sqrt(max(0.0, theta - math.sin(2 * theta) / 2 + param * math.sin(theta) ** 3)) / \
            math.sqrt(math.pi)
    raise ValueError(f"nose shape {shape!r} is not one of {', '.join(NOSE_SHAPES)}")


@dataclass(frozen=True)
class Nose:
    """The nose cone: shape, length L and base diameter (m), shape parameter, surface roughness
    (m; None: the geometry's)."""

    shape: str
    length_m: float
    diameter_m: float
    shape_parameter: float = 1.0
    roughness_m: float | None = None

    def radius_at(self, x: float) -> float:
        return nose_radius(self.shape, x, self.length_m, self.diameter_m / 2.0, self.shape_parameter)


@dataclass(frozen=True)
class Section:
    """A body tube (fore = aft diameter) or a transition, after the nose: length, fore and aft
    diameters (m), position of its fore end from the nose tip (m, filled in by Geometry)."""

    length_m: float
    fore_diameter_m: float
    aft_diameter_m: float
    position_m: float = 0.0
    roughness_m: float | None = None

    @property
    def is_transition(self) -> bool:
        return abs(self.fore_diameter_m - self.aft_diameter_m) > 1e-9


@dataclass(frozen=True)
class FinSet:
    """A trapezoidal fin set: count, root and tip chords, span (height) and leading-edge sweep
    length (m, how far the tip's leading edge is behind the root's), thickness (m), cross-section
    (square, rounded, airfoil), position of the root leading edge from the nose tip (m)."""

    count: int
    root_chord_m: float
    tip_chord_m: float
    span_m: float
    sweep_m: float
    thickness_m: float
    position_m: float
    cross_section: str = "square"
    roughness_m: float | None = None

    @property
    def area_m2(self) -> float:
        """Planform area of one fin, m^2."""
        return 0.5 * (self.root_chord_m + self.tip_chord_m) * self.span_m

    @property
    def mac_m(self) -> float:
        """Mean aerodynamic chord, m (trapezoid)."""
        a, b = self.root_chord_m, self.tip_chord_m
        return 2.0 / 3.0 * (a * a + a * b + b * b) / (a + b) if a + b > 0 else 0.0

    @property
    def mac_lead_m(self) -> float:
        """Leading edge of the mean aerodynamic chord behind the root's leading edge, m."""
        a, b = self.root_chord_m, self.tip_chord_m
        return self.sweep_m * (a + 2 * b) / (3 * (a + b)) if a + b > 0 else 0.0

    @property
    def midchord_sweep_cos(self) -> float:
        """cos of the mid-chord line's sweep angle."""
        dx = self.sweep_m + 0.5 * self.tip_chord_m - 0.5 * self.root_chord_m
        return self.span_m / math.hypot(self.span_m, dx) if self.span_m > 0 else 1.0

    @property
    def leading_edge_cos(self) -> float:
        return self.span_m / math.hypot(self.span_m, self.sweep_m) if self.span_m > 0 else 1.0


@dataclass(frozen=True)
class Protuberance:
    """A launch lug or rail buttons: count, length along the body (m), frontal height above the
    body (m) and width (m); a lug's wall thickness (m; its frontal area is the tube's annulus)."""

    kind: str  # "lug" or "buttons"
    count: int
    length_m: float
    height_m: float
    width_m: float
    wall_m: float | None = None

    @property
    def frontal_area_m2(self) -> float:
        """The frontal area of one, m^2: a lug's annulus, a button's height x diameter."""
        if self.kind == "lug":
            r = self.height_m / 2
            ri = max(0.0, r - self.wall_m) if self.wall_m is not None else 0.0
            return math.pi * (r * r - ri * ri)
        return self.height_m * self.width_m


@dataclass(frozen=True)
class Geometry:
    """The outer shape and its mass layout.

    roughness_m: the default surface roughness (OpenRocket's "normal" finish, 60 um).
    cg_m: centre of gravity of the rocket without its motor, m from the nose tip (None: unknown,
    no margin); motor_position_m: the motor's aft end from the nose tip (default: the body's
    aft end); motor_length_m: its length (the propellant's centre is its middle).
    """

    nose: Nose
    sections: tuple[Section, ...]
    fins: tuple[FinSet, ...] = ()
    protuberances: tuple[Protuberance, ...] = ()
    roughness_m: float = FINISH_ROUGHNESS_M["normal"]
    cg_m: float | None = None
    motor_position_m: float | None = None
    motor_length_m: float | None = None
    #: The sum of [[geometry.mass]] components, kg (None when the CG was given directly).
    component_mass_kg: float | None = None
    positioned: tuple[Section, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        x = self.nose.length_m
        out = []
        for s in self.sections:
            out.append(Section(s.length_m, s.fore_diameter_m, s.aft_diameter_m, x, s.roughness_m))
            x += s.length_m
        object.__setattr__(self, "positioned", tuple(out))

    @property
    def length_m(self) -> float:
        return self.nose.length_m + sum(s.length_m for s in self.sections)

    @property
    def max_diameter_m(self) -> float:
        return max([self.nose.diameter_m] + [max(s.fore_diameter_m, s.aft_diameter_m) for s in self.sections])

    @property
    def reference_area_m2(self) -> float:
        """pi d_max^2 / 4: OpenRocket's "maximum" reference type, the thesis' eq. 3.1."""
        return math.pi / 4.0 * self.max_diameter_m ** 2

    @property
    def aft_diameter_m(self) -> float:
        return self.sections[-1].aft_diameter_m if self.sections else self.nose.diameter_m

    def body_radius_at(self, x: float) -> float:
        """The body's radius (m) at x m from the nose tip (0 outside)."""
        if x < self.nose.length_m:
            return self.nose.radius_at(x)
        for s in self.positioned:
            if s.position_m <= x <= s.position_m + s.length_m:
                f = (x - s.position_m) / s.length_m if s.length_m > 0 else 0.0
                return 0.5 * (s.fore_diameter_m + (s.aft_diameter_m - s.fore_diameter_m) * f)
        return 0.0


@functools.lru_cache(maxsize=256)
def nose_wetted_area_and_volume(nose: Nose, n: int = 200) -> tuple[float, float]:
    """Wetted (outer) area (m^2) and enclosed volume (m^3) of a nose, by the trapezoid rule on n
    slices of its profile (cached: a table asks for them at every Mach number)."""
    area = vol = 0.0
    dx = nose.length_m / n
    r0 = 0.0
    for i in range(1, n + 1):
        r1 = nose.radius_at(i * dx)
        area += math.pi * (r0 + r1) * math.hypot(dx, r1 - r0)
        vol += math.pi * dx * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0
        r0 = r1
    return area, vol


def frustum_wetted_area_and_volume(length: float, d_fore: float, d_aft: float) -> tuple[float, float]:
    r0, r1 = d_fore / 2.0, d_aft / 2.0
    return (math.pi * (r0 + r1) * math.hypot(length, r1 - r0),
            math.pi * length * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0)


def stack_above(g: Geometry, aft_m: float) -> Geometry:
    """The rocket from its nose tip to aft_m (m from the tip): what flies on after the stages
    below are spent and separated.  Sections are cut at aft_m (a transition at the diameter it
    has there); fin sets whose root's leading edge is behind aft_m leave with the spent stages;
    lugs and buttons stay (they carry no position).  The motor and CG are unknown for the upper
    stack (no margin from it)."""
    if aft_m >= g.length_m - 1e-12:
        return g
    kept = []
    for s in g.positioned:
        if s.position_m >= aft_m - 1e-12:
            break
        length = min(s.length_m, aft_m - s.position_m)
        f = length / s.length_m if s.length_m > 0 else 1.0
        aft_d = s.fore_diameter_m + (s.aft_diameter_m - s.fore_diameter_m) * f
        kept.append(Section(length, s.fore_diameter_m, aft_d, roughness_m=s.roughness_m))
    fins = tuple(f for f in g.fins if f.position_m < aft_m - 1e-12)
    return Geometry(g.nose, tuple(kept), fins, g.protuberances, g.roughness_m, None, None, None)
