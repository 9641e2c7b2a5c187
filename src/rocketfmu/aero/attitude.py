"""What the rocket's axis needs to turn (core.model.Attitude) from its geometry and masses.

Pure functions, SI, positions in m from the nose tip.

- Normal-force sums: S0 = sum CNa_i (1/rad), S1 = sum CNa_i x_i (m/rad), S2 = sum CNa_i x_i^2
  (m^2/rad) over the lifting components of aero.stability.surface_terms (Barrowman 1967 as
  extended in Niskanen 2009, chapter 3.2), per Mach number, referred to pi d_max^2 / 4.  The CP
  is S1 / S0; about a CG x_cg the damping sum is S2 - 2 x_cg S1 + x_cg^2 S0.
- Masses: the structure without its motor at the geometry's CG, the motor's casing and the
  propellant at the motor's centre (aero.motor_cg_m).  The transverse (pitch = yaw) moments of
  inertia add about a common axis by the parallel-axis theorem (Steiner: I = I_cg + m d^2, e.g.
  Meriam & Kraige, *Engineering Mechanics: Dynamics*, appendix B); the rocket's inertia as the sum
  of its components' own inertias moved to its CG is OpenRocket's (Niskanen 2009, section 3.4:
  components' masses and moments of inertia combined about the whole's CG).
- Own inertias about a transverse axis through their centre (standard results, e.g. Meriam &
  Kraige table D/4): a uniform rod m L^2/12; a solid cylinder m (L^2/12 + r^2/4); a thin tube
  m (L^2/12 + r^2/2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.model import Attitude
from . import TABLE_MACH, motor_cg_m
from .geometry import Geometry
from .stability import surface_terms


@dataclass(frozen=True)
class MassComponent:
    """One [[geometry.mass]] component: mass (kg), the position of its CG (m from the nose tip),
    and its length (m; None: a point mass, else a uniform solid cylinder of the body's radius
    there)."""

    mass_kg: float
    position_m: float
    length_m: float | None = None


@dataclass(frozen=True)
class MassLayout:
    """The [geometry]'s inertia data: inertia_kg_m2, the transverse moment of inertia (kg m^2) of
    the rocket WITHOUT its motor about its CG without motor (RocketPy's Rocket ``inertia``,
    OpenRocket's override convention), or None; components, the [[geometry.mass]] list."""

    inertia_kg_m2: float | None = None
    components: tuple[MassComponent, ...] = ()


@dataclass(frozen=True)
class StabilitySpec:
    """A [stability] table (a rocket without [geometry]): the static margin at liftoff
    (calibres, > 0), the total CN_alpha (1/rad, referred to the stage's pi d^2 / 4), the rocket's
    length (m; None: not given) and its transverse inertia about the CG (kg m^2; None: a uniform
    rod of the length)."""

    margin_cal: float
    cn_alpha: float
    length_m: float | None = None
    inertia_kg_m2: float | None = None


def rod_inertia_kg_m2(mass_kg: float, length_m: float) -> float:
    """A uniform slender rod about a transverse axis through its centre: m L^2 / 12, kg m^2."""
    return mass_kg * length_m * length_m / 12.0


def solid_cylinder_inertia_kg_m2(mass_kg: float, length_m: float, radius_m: float) -> float:
    """A uniform solid cylinder about a transverse axis through its centre: m (L^2/12 + r^2/4)."""
    return mass_kg * (length_m * length_m / 12.0 + radius_m * radius_m / 4.0)


def thin_tube_inertia_kg_m2(mass_kg: float, length_m: float, radius_m: float) -> float:
    """A thin-walled tube about a transverse axis through its centre: m (L^2/12 + r^2/2)."""
    return mass_kg * (length_m * length_m / 12.0 + radius_m * radius_m / 2.0)


def attitude_tables(g: Geometry, mach=TABLE_MACH) -> tuple[tuple, tuple, tuple, tuple]:
    """(mach, S0 1/rad, S1 m/rad, S2 m^2/rad) on the Mach knots: the sums over surface_terms of
    CNa_i, CNa_i x_i and CNa_i x_i^2 (x_i m from the nose tip), referred to g.reference_area_m2."""
    s0, s1, s2 = [], [], []
    for m in mach:
        terms = surface_terms(g, m)
        s0.append(sum(c for c, _ in terms))
        s1.append(sum(c * x for c, x in terms))
        s2.append(sum(c * x * x for c, x in terms))
    return tuple(mach), tuple(s0), tuple(s1), tuple(s2)


def inertia_source(layout: MassLayout | None) -> str:
    """Where a geometry's structure inertia comes from, in words (the note of geometry_attitude)."""
    if layout is not None and layout.inertia_kg_m2 is not None:
        return "inertia: [geometry] inertia_kg_m2 (the rocket without motor) and the casing by the parallel-axis theorem"
    if layout is not None and sum(c.mass_kg for c in layout.components) > 0:
        return (f"inertia: {len(layout.components)} [[geometry.mass]] components (point masses, or solid cylinders "
                f"with length_m) by the parallel-axis theorem, and the casing")
    return ("inertia: a uniform rod of the body length, m L^2/12 (an estimate: the file gives no [geometry] "
            "inertia_kg_m2 or [[geometry.mass]] components)")


def structure_inertia_kg_m2(g: Geometry, structure_mass_kg: float, layout: MassLayout | None = None) -> float:
    """The transverse inertia (kg m^2) of the structure without motor about its CG g.cg_m.

    (a) layout.inertia_kg_m2 as given; (b) else the [[geometry.mass]] components, each a point
    mass or (with length_m) a solid cylinder of the body's radius at its position,
    m (L^2/12 + r^2/4), moved to their common CG by the parallel-axis theorem and scaled to
    structure_mass_kg (their radius of gyration kept: the flight flies the stage's mass);
    (c) else a uniform rod of the body length, m L^2 / 12."""
    if layout is not None and layout.inertia_kg_m2 is not None:
        return layout.inertia_kg_m2
    comps = layout.components if layout is not None else ()
    total = sum(c.mass_kg for c in comps)
    if total > 0:
        xc = sum(c.mass_kg * c.position_m for c in comps) / total
        i = 0.0
        for c in comps:
            own = (solid_cylinder_inertia_kg_m2(c.mass_kg, c.length_m, g.body_radius_at(c.position_m))
                   if c.length_m else 0.0)
            i += own + c.mass_kg * (c.position_m - xc) ** 2
        return i * structure_mass_kg / total
    return rod_inertia_kg_m2(structure_mass_kg, g.length_m)


def geometry_attitude(g: Geometry, structure_mass_kg: float, casing_mass_kg: float,
                      layout: MassLayout | None = None, mach=TABLE_MACH) -> tuple[Attitude, str]:
    """(core.model.Attitude, the inertia's source in words) of a single-stage rocket.

    structure_mass_kg: the rocket without motor (kg), at g.cg_m; casing_mass_kg: the motor's dry
    mass (kg), at the motor's centre aero.motor_cg_m(g), as is the propellant.  dry = structure +
    casing; its inertia about the dry CG is the structure's (structure_inertia_kg_m2) plus the
    casing's own, a thin tube of the motor's length and the body's radius r at its centre,
    m (L^2/12 + r^2/2), each moved to the dry CG by the parallel-axis theorem.  The propellant's
    own inertia per kg is L^2/12 + r^2/4, a solid cylinder of the motor's length and the body's
    radius (the r^2 term is 3 r^2 / L^2 of the first, 4-5 % for the presets' motors, and the body's
    radius bounds the grains' from above; the propellant's own inertia is itself a fraction of a
    per cent of a rocket's).  ValueError without the geometry's CG."""
    if g.cg_m is None:
        raise ValueError("the rocket's attitude needs the geometry's CG ([geometry] cg_m or [[geometry.mass]])")
    xs, xm = g.cg_m, motor_cg_m(g)
    length = g.motor_length_m or 0.0
    r = g.body_radius_at(xm)
    ms, mc = structure_mass_kg, casing_mass_kg
    md = ms + mc
    xd = (ms * xs + mc * xm) / md
    i_dry = (structure_inertia_kg_m2(g, ms, layout) + ms * (xs - xd) ** 2
             + thin_tube_inertia_kg_m2(mc, length, r) + mc * (xm - xd) ** 2)
    mach_k, s0, s1, s2 = attitude_tables(g, mach)
    att = Attitude(mach_k, s0, s1, s2, g.reference_area_m2, md, xd, i_dry, xm,
                   length * length / 12.0 + r * r / 4.0)
    return att, inertia_source(layout)


def stability_attitude(spec: StabilitySpec, diameter_m: float, dry_mass_kg: float,
                       inertia_kg_m2: float) -> Attitude:
    """core.model.Attitude of a [stability] table: one Mach knot, the CG fixed at x = 0 (dry and
    propellant alike, so CG and inertia stay constant), the CP at x = margin_cal * diameter_m
    behind it (S1 / S0 = the margin's arm), S0 = cn_alpha referred to pi diameter^2 / 4 and
    S2 = cn_alpha x_cp^2: the damping as if all lift acted at the CP (the minimal assumption a
    margin and a CN_alpha allow; lift spread fore and aft damps more).  inertia_kg_m2: the
    transverse inertia about the CG (kg m^2), constant (propellant_gyration 0)."""
    x_cp = spec.margin_cal * diameter_m
    cn = spec.cn_alpha
    return Attitude((0.0,), (cn,), (cn * x_cp,), (cn * x_cp * x_cp,), math.pi / 4.0 * diameter_m ** 2,
                    dry_mass_kg, 0.0, inertia_kg_m2, 0.0, 0.0)
