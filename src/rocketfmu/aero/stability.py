"""Centre of pressure, centre of gravity and static margin.  Pure functions, SI, positions in m
from the nose tip, normal-force slopes per radian referred to pi d_max^2 / 4.

Centre of pressure (J. Barrowman, *The practical calculation of the aerodynamic characteristics
of slender finned vehicles*, M.Sc. thesis, Catholic University of America, 1967, as extended in
Niskanen 2009, chapter 3.2):

- bodies of revolution (nose, transitions): CN_alpha = 2 (A_aft - A_fore) / A_ref at
  X = (L A_aft - V) / (A_aft - A_fore) from the component's fore end (V its volume): a cone
  gives 2/3 L, the classic result;
- body lift (Niskanen eq. 3.26, OpenRocket's extension): CN = K (A_plan / A_ref) sin^2(alpha) with
  K = 1.1 at the planform's centroid; its slope vanishes as alpha -> 0, so it moves the CP
  only at an angle of attack (``aoa_rad``);
- fins: one fin's CN_alpha = 2 pi s^2 / A_ref / (1 + sqrt(1 + (beta s^2 / (A_f cos G_c))^2))
  (Diederich's planform correlation, Niskanen eq. 3.39), beta = sqrt(1 - M^2), times N/2 for N
  fins (the sum of sin^2 of their angles), times 0.948 ... 0.81 for 5 ... 8 fins (fin-fin
  interference), times 1 + r / (s + r) (body-fin interference, Barrowman); at the quarter of the
  mean aerodynamic chord subsonic (M <= 0.5), moving to (A_R beta - 0.67) / (2 A_R beta - 1)
  of it at M 2 (A_R = 2 s^2 / A_f), smoothly between.  Above M 1.5 one fin's slope follows linear
  supersonic theory, 4 / beta A_f / A_ref, joined to the subsonic value over M 0.9-1.5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .geometry import FinSet, Geometry, nose_wetted_area_and_volume

FIN_INTERFERENCE = {5: 0.948, 6: 0.913, 7: 0.854, 8: 0.81}


@dataclass(frozen=True)
class StabilityPoint:
    """CP (m from the nose tip) and total CN_alpha (1/rad) at one Mach number."""

    mach: float
    cp_m: float
    cn_alpha: float


def _body_of_revolution_terms(g: Geometry) -> list[tuple[float, float]]:
    """(CN_alpha 1/rad, CP m from the nose tip) of the nose and of each transition (Barrowman)."""
    a_ref = g.reference_area_m2
    terms = []
    # nose
    r = g.nose.diameter_m / 2
    _, vol = nose_wetted_area_and_volume(g.nose)
    a_aft = math.pi * r * r
    terms.append((2 * a_aft / a_ref, (g.nose.length_m * a_aft - vol) / a_aft))
    for s in g.positioned:
        if not s.is_transition:
            continue
        a0, a1 = math.pi * (s.fore_diameter_m / 2) ** 2, math.pi * (s.aft_diameter_m / 2) ** 2
        r0, r1 = s.fore_diameter_m / 2, s.aft_diameter_m / 2
        v = math.pi * s.length_m * (r0 * r0 + r0 * r1 + r1 * r1) / 3
        terms.append((2 * (a1 - a0) / a_ref, s.position_m + (s.length_m * a1 - v) / (a1 - a0)))
    return terms


def _body_lift_term(g: Geometry, aoa_rad: float) -> tuple[float, float]:
    """Body lift over the planform (projected side area) at its centroid (Niskanen eq. 3.26):
    (CN / alpha 1/rad, centroid m from the nose tip) at a non-zero angle of attack."""
    n = 400
    dx = g.length_m / n
    area = moment = 0.0
    for i in range(n):
        x = (i + 0.5) * dx
        w = 2 * g.body_radius_at(x) * dx
        area += w
        moment += w * x
    cn = 1.1 * area / g.reference_area_m2 * math.sin(aoa_rad) ** 2
    return cn / aoa_rad, moment / area


def surface_terms(g: Geometry, mach: float) -> list[tuple[float, float]]:
    """The lifting components at zero angle of attack, [(CN_alpha 1/rad referred to pi d_max^2 / 4,
    CP m from the nose tip)]: the nose, each transition, then each fin set (Barrowman 1967 as
    extended in Niskanen 2009, chapter 3.2; see the module docstring).  The body's own lift is
    quadratic in the angle and has no slope at zero, so it is not among them.  The terms
    center_of_pressure sums, and core.model.Attitude's S0, S1, S2 (aero.attitude)."""
    terms = _body_of_revolution_terms(g)
    for f in g.fins:
        terms.append((fin_cn_alpha(f, g, mach), fin_cp_m(f, mach)))
    return terms


def fin_cn_alpha(f: FinSet, g: Geometry, mach: float) -> float:
    """CN_alpha (1/rad) of a fin set with body interference, referred to A_ref."""
    a_ref = g.reference_area_m2
    s, af = f.span_m, f.area_m2
    if s <= 0 or af <= 0:
        return 0.0

    def sub(m):
        beta = math.sqrt(max(1e-6, 1 - m * m))
        return 2 * math.pi * s * s / a_ref / (1 + math.sqrt(1 + (beta * s * s / (af * f.midchord_sweep_cos)) ** 2))

    def sup(m):  # linear supersonic theory: 4 / beta per unit planform area (one fin)
        return 4.0 / math.sqrt(m * m - 1) * af / a_ref

    if mach <= 0.9:
        one = sub(mach)
    elif mach >= 1.5:
        one = sup(mach)
    else:
        w = (mach - 0.9) / 0.6
        w = w * w * (3 - 2 * w)
        one = sub(0.9) * (1 - w) + sup(1.5) * w
    cn = one * f.count / 2.0 * FIN_INTERFERENCE.get(f.count, 1.0 if f.count <= 4 else 0.75)
    r = g.body_radius_at(f.position_m + 0.5 * f.root_chord_m)
    return cn * (1 + r / (s + r))


def fin_cp_m(f: FinSet, mach: float) -> float:
    """The fin set's CP, m from the nose tip."""
    ar = 2 * f.span_m ** 2 / f.area_m2 if f.area_m2 > 0 else 1.0
    if mach <= 0.5:
        k = 0.25
    else:
        beta2 = math.sqrt(3.0)  # beta at M 2
        k2 = (ar * beta2 - 0.67) / (2 * ar * beta2 - 1)
        if mach >= 2.0:
            beta = math.sqrt(mach * mach - 1)
            k = (ar * beta - 0.67) / (2 * ar * beta - 1)
        else:
            w = (mach - 0.5) / 1.5
            w = w * w * (3 - 2 * w)
            k = 0.25 * (1 - w) + k2 * w
    return f.position_m + f.mac_lead_m + k * f.mac_m


def center_of_pressure(g: Geometry, mach: float, aoa_rad: float = 0.0) -> StabilityPoint:
    """The CP (m from the nose tip) and total CN_alpha (1/rad) at a Mach number: the weighted mean
    of surface_terms, with the body lift at a non-zero angle of attack aoa_rad (rad)."""
    terms = surface_terms(g, mach)
    if aoa_rad:
        terms.append(_body_lift_term(g, aoa_rad))
    cn = sum(c for c, _ in terms)
    cp = sum(c * x for c, x in terms) / cn if cn > 0 else float("nan")
    return StabilityPoint(mach, cp, cn)


def center_of_gravity(structure_mass_kg: float, structure_cg_m: float, motor_mass_kg: float,
                      motor_cg_m: float) -> float:
    """CG (m from the nose tip) of the structure and the motor (casing plus propellant left)."""
    total = structure_mass_kg + motor_mass_kg
    return (structure_mass_kg * structure_cg_m + motor_mass_kg * motor_cg_m) / total


def static_margin_cal(cp_m: float, cg_m: float, diameter_m: float) -> float:
    """(CP - CG) / d, calibers."""
    return (cp_m - cg_m) / diameter_m
