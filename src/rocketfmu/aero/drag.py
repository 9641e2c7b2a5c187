"""Drag coefficient from geometry: the component build-up of S. Niskanen, *Development of an Open
Source model rocket simulation software* (M.Sc. thesis, Helsinki University of Technology, 2009),
chapter 3.4, which OpenRocket implements.  Pure functions, SI; all coefficients are referred to
the reference area pi d_max^2 / 4.

C_D = C_friction + C_pressure + C_base:

- friction (section 3.4.1): a skin-friction coefficient Cf of the whole rocket's Reynolds number
  Re = V L / nu (L the rocket's length): 1.48e-2 below Re = 1e4, else turbulent
  1 / (1.50 ln Re - 5.6)^2, corrected for compressibility (1 - 0.1 M^2 subsonic,
  (1 + 0.15 M^2)^-0.58 supersonic, blended over M 0.9-1.1); the roughness-limited value
  0.032 (Rs / L)^0.2 (corrected by 1 - 0.1 M^2 or 1 / (1 + 0.18 M^2)) takes over when larger
  (above Re 1e6).  It acts on the wetted areas: body x (1 + 1 / (2 f_B)), f_B = L / d_max;
  fins (both sides) x (1 + 2 t / c_mac);
- pressure (3.4.2): nose and expanding transitions by their slope and Mach (below); fin
  leading edges, rounded (1 - M^2)^-0.417 - 1 (M < 0.9) or square at the stagnation pressure
  0.85 (1 + M^2/4 + M^4/40) (M <= 1), times cos^2 of the leading edge's sweep, trailing edges at
  the base pressure (square), half of it (rounded) or none (airfoil), all over span x thickness;
  boattails by their length-to-step ratio gamma (full base drag at gamma < 1, none above 3);
  lugs and buttons at 0.7 (stagnation + base) over their frontal area (OpenRocket's tube model);
- base (3.4.3): 0.12 + 0.13 M^2 (M <= 1), 0.25 / M above, over every backward-facing step and the
  aft end.

Nose pressure drag: at Mach 0, 0.8 sin^2(phi) with phi the half-angle of the cone of the same
length and base (Niskanen eq. 3.86); at Mach 1, sin(phi) times a shape factor (1 for a cone,
0.72 (p - 0.5)^2 + 0.82 for an ogive of parameter p, after Niskanen's fig. 3.9); in between
C0 + (C1 - C0) M^b, b = 15.3 (NOSE_RISE_EXPONENT); supersonic, the slender-cone value 2.1 sin^2(phi) + 0.5 sin(phi) /
sqrt(M^2 - 1) times the same factor, joined to Mach 1 linearly over 1-1.3.  The table of
Cd against Mach is continuous everywhere (tested).

Power on: OpenRocket 13.05 keeps the base drag while the motor burns (its export of PSAS
Launch 10: base Cd 0.244 just before burnout, 0.241 just after, at Mach 0.97), and so does this
build-up by default (the plume fills part of the base in reality, see Niskanen 3.4.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .geometry import Geometry, frustum_wetted_area_and_volume, nose_wetted_area_and_volume

#: Dynamic viscosity of air, Sutherland's law (US 1976, eq. 51): beta T^1.5 / (T + S).
SUTHERLAND_BETA = 1.458e-6
SUTHERLAND_S_K = 110.4


def dynamic_viscosity(temperature_k: float) -> float:
    """Air's dynamic viscosity, Pa s (US 1976 standard, eq. 51)."""
    return SUTHERLAND_BETA * temperature_k ** 1.5 / (temperature_k + SUTHERLAND_S_K)


def base_cd(mach: float) -> float:
    """Base pressure coefficient (Niskanen eq. 3.94)."""
    return 0.12 + 0.13 * mach * mach if mach <= 1.0 else 0.25 / mach


def stagnation_cd(mach: float) -> float:
    """Pressure coefficient of a blunt face: 0.85 q_stag / q (Niskanen eq. 3.89)."""
    if mach <= 1.0:
        ratio = 1.0 + mach ** 2 / 4.0 + mach ** 4 / 40.0
    else:
        ratio = 1.84 - 0.76 / mach ** 2 + 0.166 / mach ** 4 + 0.035 / mach ** 6
    return 0.85 * ratio


def skin_friction(re: float, mach: float, roughness_m: float, length_m: float) -> float:
    """Skin-friction coefficient Cf (see the module docstring)."""
    if re < 1e4:
        cf = 1.48e-2
    else:
        cf = 1.0 / (1.50 * math.log(re) - 5.6) ** 2
    sub, sup = 1.0 - 0.1 * mach ** 2, (1.0 + 0.15 * mach ** 2) ** -0.58
    cf *= _blend(mach, sub, sup)
    rough = 0.0
    if roughness_m > 0:
        r_sub, r_sup = 1.0 - 0.1 * mach ** 2, 1.0 / (1.0 + 0.18 * mach ** 2)
        rough = 0.032 * (roughness_m / length_m) ** 0.2 * _blend(mach, r_sub, r_sup)
    return rough if (re > 1e6 and rough > cf) else cf


def _blend(mach, sub, sup):
    if mach < 0.9:
        return sub
    if mach > 1.1:
        return sup
    f = (mach - 0.9) / 0.2
    return sub * (1 - f) + sup * f


#: Subsonic rise of nose pressure drag as M^b: the transonic data Niskanen tabulates from Hoerner
#: (his fig. 3.9; a cone: 0.015 at M 0.9 against 0.078 at M 1) put a fifth of the rise at M 0.9,
#: so b = ln 0.2 / ln 0.9.
NOSE_RISE_EXPONENT = math.log(0.2) / math.log(0.9)


def nose_pressure_cd(sin_phi: float, mach: float, factor: float = 1.0) -> float:
    """Pressure drag of a nose (or expanding transition) over its frontal area (module docstring)."""
    c0 = 0.8 * sin_phi ** 2
    c1 = factor * sin_phi
    if mach <= 1.0:
        return c0 + (c1 - c0) * mach ** NOSE_RISE_EXPONENT
    c13 = factor * (2.1 * sin_phi ** 2 + 0.5 * sin_phi / math.sqrt(1.3 ** 2 - 1.0))
    if mach < 1.3:
        return c1 + (c13 - c1) * (mach - 1.0) / 0.3
    return factor * (2.1 * sin_phi ** 2 + 0.5 * sin_phi / math.sqrt(mach * mach - 1.0))


def _shape_factor(shape: str, param: float) -> float:
    if shape == "conical":
        return 1.0
    if shape == "ogive":
        return 0.72 * (param - 0.5) ** 2 + 0.82
    # Elliptical, power, parabolic and Haack noses: smooth shoulders as the tangent ogive's.
    return 0.72 * 0.25 + 0.82


@dataclass(frozen=True)
class DragBreakdown:
    """Drag coefficients at one Mach number and Reynolds number (reference area pi d_max^2/4)."""

    mach: float
    reynolds: float
    friction: float
    pressure: float
    base: float

    @property
    def total(self) -> float:
        return self.friction + self.pressure + self.base


def drag(g: Geometry, mach: float, reynolds: float) -> DragBreakdown:
    """The component build-up at a Mach number and the rocket's Reynolds number V L / nu."""
    a_ref = g.reference_area_m2
    length = g.length_m
    # -- friction
    body_wet = []  # (wetted area, roughness)
    s_nose, _ = nose_wetted_area_and_volume(g.nose)
    body_wet.append((s_nose, g.nose.roughness_m or g.roughness_m))
    for s in g.positioned:
        s_wet, _ = frustum_wetted_area_and_volume(s.length_m, s.fore_diameter_m, s.aft_diameter_m)
        body_wet.append((s_wet, s.roughness_m or g.roughness_m))
    fb = length / g.max_diameter_m
    friction = sum(skin_friction(reynolds, mach, r, length) * a for a, r in body_wet) * (1 + 1 / (2 * fb))
    for f in g.fins:
        cf = skin_friction(reynolds, mach, f.roughness_m or g.roughness_m, length)
        friction += cf * (1 + 2 * f.thickness_m / f.mac_m) * 2 * f.area_m2 * f.count if f.mac_m > 0 else 0.0
    for p in g.protuberances:  # lugs and buttons: their outer surface
        cf = skin_friction(reynolds, mach, g.roughness_m, length)
        friction += cf * p.count * p.length_m * (2 * p.height_m + p.width_m)
    friction /= a_ref
    # -- pressure
    cb = base_cd(mach)
    r = g.nose.diameter_m / 2
    sin_phi = r / math.hypot(g.nose.length_m, r)
    pressure = nose_pressure_cd(sin_phi, mach, _shape_factor(g.nose.shape, g.nose.shape_parameter)) * \
        math.pi * r * r
    for s in g.positioned:
        if not s.is_transition:
            continue
        r0, r1 = s.fore_diameter_m / 2, s.aft_diameter_m / 2
        step = math.pi * abs(r1 * r1 - r0 * r0)
        if r1 > r0:  # a shoulder: a cone frustum facing the flow
            pressure += nose_pressure_cd((r1 - r0) / math.hypot(s.length_m, r1 - r0), mach) * step
        else:  # a boattail: part of the base pressure, by its length-to-step ratio
            gamma = s.length_m / (2 * (r0 - r1))
            pressure += cb * min(1.0, max(0.0, (3.0 - gamma) / 2.0)) * step
    cs = stagnation_cd(mach)
    for f in g.fins:
        if f.cross_section == "square":
            le = cs
        elif mach < 0.9:
            le = (1 - mach ** 2) ** -0.417 - 1
        elif mach < 1.0:
            le = 1 - 1.785 * (mach - 0.9)
        else:
            le = 1.214 - 0.502 / mach ** 2 + 0.1095 / mach ** 4
        le *= f.leading_edge_cos ** 2
        te = {"square": cb, "rounded": cb / 2}.get(f.cross_section, 0.0)
        pressure += (le + te) * f.span_m * f.thickness_m * f.count
    for p in g.protuberances:  # a blunt face and its wake: 0.7 (stagnation + base), OpenRocket's tube model
        pressure += 0.7 * (cs + cb) * p.count * p.frontal_area_m2
    pressure /= a_ref
    # -- base: every backward-facing step and the aft end
    base = 0.0
    aft = [g.nose.diameter_m] + [sec.aft_diameter_m for sec in g.positioned]
    fore_next = [sec.fore_diameter_m for sec in g.positioned] + [0.0]
    for d_here, d_next in zip(aft, fore_next):
        if d_next < d_here:
            base += cb * math.pi / 4 * (d_here ** 2 - d_next ** 2)
    base /= a_ref
    return DragBreakdown(mach, reynolds, friction, pressure, base)
