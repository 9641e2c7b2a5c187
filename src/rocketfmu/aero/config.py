"""The rocket file's [geometry] table turned into a Geometry, every problem collected.

Documented field by field in docs/rocket-format.md.  Lengths in m, positions from the nose tip.
"""

from __future__ import annotations

import math

from .attitude import MassComponent, MassLayout, StabilitySpec
from .geometry import (CROSS_SECTIONS, FINISH_ROUGHNESS_M, NOSE_ALIASES, NOSE_SHAPES, FinSet, Geometry, Nose,
                       Protuberance, Section)

_GEOMETRY = {"nose", "section", "fins", "lug", "buttons", "roughness_m", "finish", "cg_m", "motor_position_m",
             "motor_length_m", "mass", "inertia_kg_m2"}
_MASS = {"name", "mass_kg", "position_m", "length_m"}
_STABILITY = {"margin_cal", "cn_alpha", "length_m", "inertia_kg_m2"}
_NOSE = {"shape", "length_m", "diameter_m", "shape_parameter", "roughness_m", "finish"}
_SECTION = {"length_m", "diameter_m", "fore_diameter_m", "aft_diameter_m", "roughness_m", "finish"}
_FINS = {"count", "root_chord_m", "tip_chord_m", "span_m", "sweep_m", "thickness_m", "position_m", "cross_section",
         "roughness_m", "finish"}
#: A fin set's thickness when [[geometry.fins]] gives none, m: OpenRocket's default fin thickness
#: (FinSet.thickness = 0.003 in its source, openrocket/openrocket core/.../rocketcomponent/FinSet.java).
FIN_THICKNESS_M = 0.003
_LUG = {"count", "length_m", "diameter_m", "thickness_m"}
_BUTTONS = {"count", "diameter_m", "height_m"}


def _num(problems, where, t, key, *, default=None, positive=False, nonneg=False, required=True):
    v = t.get(key, default)
    if v is None:
        if required:
            problems.append(f"{where}{key} is missing")
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        problems.append(f"{where}{key} = {v!r} is not a finite number")
        return None
    if positive and not v > 0:
        problems.append(f"{where}{key} = {v!r} must be > 0")
        return None
    if nonneg and v < 0:
        problems.append(f"{where}{key} = {v!r} must be >= 0")
        return None
    return float(v)


def _unknown(problems, where, t, allowed):
    for k in t:
        if k not in allowed:
            problems.append(f"{where}unknown field {k!r} (allowed: {', '.join(sorted(allowed))})")


def _roughness(problems, where, t, default=None):
    if "finish" in t and "roughness_m" in t:
        problems.append(f"{where}give finish or roughness_m, not both")
    if "finish" in t:
        f = str(t["finish"]).lower()
        if f not in FINISH_ROUGHNESS_M:
            problems.append(f"{where}finish = {t['finish']!r} is not one of {', '.join(FINISH_ROUGHNESS_M)}")
            return default
        return FINISH_ROUGHNESS_M[f]
    return _num(problems, where, t, "roughness_m", default=default, nonneg=True, required=False)


def _list(problems, where, value):
    if value is None:
        return []
    if isinstance(value, dict):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        problems.append(f"{where}must be tables ([[...]])")
        return []
    return value


def parse_geometry(problems: list, t: dict) -> Geometry | None:
    """A Geometry from the [geometry] table; problems appended (None when unusable)."""
    return parse_geometry_and_layout(problems, t)[0]


def parse_geometry_and_layout(problems: list, t: dict) -> tuple[Geometry | None, MassLayout | None]:
    """(Geometry, MassLayout) from the [geometry] table: the shape and CG, and the inertia data
    (inertia_kg_m2, the [[geometry.mass]] components); problems appended (None, None when
    unusable)."""
    n0 = len(problems)
    _unknown(problems, "[geometry] ", t, _GEOMETRY)
    nose_t = t.get("nose")
    if not isinstance(nose_t, dict):
        problems.append("[geometry] needs a [geometry.nose] table (shape, length_m, diameter_m)")
        return None, None
    w = "[geometry.nose] "
    _unknown(problems, w, nose_t, _NOSE)
    shape = str(nose_t.get("shape", "ogive")).lower()
    param = None
    if shape in NOSE_ALIASES:
        shape, param = NOSE_ALIASES[shape]
    if shape not in NOSE_SHAPES:
        problems.append(f"{w}shape = {nose_t.get('shape')!r} is not one of {', '.join(NOSE_SHAPES)}, tangent-ogive, "
                        f"von-karman, lv-haack")
        shape = "ogive"
    if param is None:
        param = _num(problems, w, nose_t, "shape_parameter", default={"ogive": 1.0, "power": 0.5,
                                                                       "parabolic": 1.0}.get(shape, 0.0))
    nose = Nose(shape, _num(problems, w, nose_t, "length_m", positive=True) or 1.0,
                _num(problems, w, nose_t, "diameter_m", positive=True) or 1.0, param if param is not None else 1.0,
                _roughness(problems, w, nose_t))
    sections = []
    prev = nose.diameter_m
    for i, st in enumerate(_list(problems, "[[geometry.section]] ", t.get("section")), start=1):
        w = f"[[geometry.section]] {i}: "
        _unknown(problems, w, st, _SECTION)
        length = _num(problems, w, st, "length_m", positive=True) or 0.0
        if "diameter_m" in st and ("fore_diameter_m" in st or "aft_diameter_m" in st):
            problems.append(f"{w}diameter_m is a body tube's; a transition gives fore_diameter_m and aft_diameter_m")
        if "diameter_m" in st:
            fore = aft = _num(problems, w, st, "diameter_m", positive=True) or prev
        else:
            fore = _num(problems, w, st, "fore_diameter_m", default=prev, positive=True) or prev
            aft = _num(problems, w, st, "aft_diameter_m", default=fore, positive=True) or fore
        sections.append(Section(length, fore, aft, roughness_m=_roughness(problems, w, st)))
        prev = aft
    if not sections:
        problems.append("[geometry] needs at least one [[geometry.section]] (a body tube) behind the nose")
    fins = []
    for i, ft in enumerate(_list(problems, "[[geometry.fins]] ", t.get("fins")), start=1):
        w = f"[[geometry.fins]] {i}: "
        _unknown(problems, w, ft, _FINS)
        count = ft.get("count")
        if not isinstance(count, int) or isinstance(count, bool) or not 1 <= count <= 8:
            problems.append(f"{w}count = {count!r} must be a whole number of fins, 1 to 8")
            count = 3
        cs = str(ft.get("cross_section", "square")).lower()
        if cs not in CROSS_SECTIONS:
            problems.append(f"{w}cross_section = {ft.get('cross_section')!r} is not one of {', '.join(CROSS_SECTIONS)}")
            cs = "square"
        fins.append(FinSet(count, _num(problems, w, ft, "root_chord_m", positive=True) or 0.1,
                           _num(problems, w, ft, "tip_chord_m", default=0.0, nonneg=True) or 0.0,
                           _num(problems, w, ft, "span_m", positive=True) or 0.1,
                           _num(problems, w, ft, "sweep_m", default=0.0) or 0.0,
                           _num(problems, w, ft, "thickness_m", default=FIN_THICKNESS_M, positive=True)
                           or FIN_THICKNESS_M,
                           _num(problems, w, ft, "position_m", nonneg=True) or 0.0, cs, _roughness(problems, w, ft)))
    prot = []
    for i, lt in enumerate(_list(problems, "[[geometry.lug]] ", t.get("lug")), start=1):
        w = f"[[geometry.lug]] {i}: "
        _unknown(problems, w, lt, _LUG)
        d = _num(problems, w, lt, "diameter_m", positive=True) or 0.01
        prot.append(Protuberance("lug", int(lt.get("count", 1)), _num(problems, w, lt, "length_m", positive=True) or 0.05,
                                 d, d, _num(problems, w, lt, "thickness_m", positive=True, required=False)))
    for i, bt in enumerate(_list(problems, "[[geometry.buttons]] ", t.get("buttons")), start=1):
        w = f"[[geometry.buttons]] {i}: "
        _unknown(problems, w, bt, _BUTTONS)
        d = _num(problems, w, bt, "diameter_m", positive=True) or 0.01
        prot.append(Protuberance("buttons", int(bt.get("count", 2)), d,
                                 _num(problems, w, bt, "height_m", positive=True) or 0.01, d))
    rough = _roughness(problems, "[geometry] ", t, FINISH_ROUGHNESS_M["normal"])
    cg = _num(problems, "[geometry] ", t, "cg_m", nonneg=True, required=False)
    masses = _list(problems, "[[geometry.mass]] ", t.get("mass"))
    components = []
    if masses:
        # Component masses and their CG positions: the structure's CG is their weighted mean.
        total = moment = 0.0
        for i, mt in enumerate(masses, start=1):
            w = f"[[geometry.mass]] {i}: "
            _unknown(problems, w, mt, _MASS)
            m = _num(problems, w, mt, "mass_kg", nonneg=True) or 0.0
            x = _num(problems, w, mt, "position_m", nonneg=True) or 0.0
            length = _num(problems, w, mt, "length_m", positive=True, required=False)
            components.append(MassComponent(m, x, length))
            total += m
            moment += m * x
        if cg is not None:
            problems.append("[geometry] give cg_m or [[geometry.mass]] components, not both")
        elif total > 0:
            cg = moment / total
        mass_sum = total
    else:
        mass_sum = None
    g_kw = dict(cg_m=cg,
                motor_position_m=_num(problems, "[geometry] ", t, "motor_position_m", positive=True, required=False),
                motor_length_m=_num(problems, "[geometry] ", t, "motor_length_m", positive=True, required=False))
    inertia = _num(problems, "[geometry] ", t, "inertia_kg_m2", positive=True, required=False)
    if len(problems) > n0:
        return None, None
    g = Geometry(nose, tuple(sections), tuple(fins), tuple(prot), rough if rough is not None else 60e-6,
                 component_mass_kg=mass_sum, **g_kw)
    for f in g.fins:
        if f.position_m + f.root_chord_m > g.length_m + 1e-6:
            problems.append(f"[[geometry.fins]]: the root ends at {f.position_m + f.root_chord_m:g} m, behind the "
                            f"body's end at {g.length_m:g} m")
    if len(problems) > n0:
        return None, None
    return g, MassLayout(inertia, tuple(components))


def parse_stability(problems: list, t: dict, default_length_m: float | None = None) -> StabilitySpec | None:
    """A StabilitySpec from the [stability] table (a rocket without [geometry]); problems appended
    (None when unusable).  length_m defaults to the file's length_m; it is needed only for the
    default inertia (a uniform rod), so without inertia_kg_m2 one of them must be given."""
    n0 = len(problems)
    w = "[stability] "
    _unknown(problems, w, t, _STABILITY)
    margin = _num(problems, w, t, "margin_cal", positive=True)
    cn = _num(problems, w, t, "cn_alpha", positive=True)
    length = _num(problems, w, t, "length_m", positive=True, required=False)
    inertia = _num(problems, w, t, "inertia_kg_m2", positive=True, required=False)
    if "length_m" not in t:
        length = default_length_m
    if length is None and inertia is None and "length_m" not in t and "inertia_kg_m2" not in t:
        problems.append(f"{w}length_m is missing: the default inertia (a uniform rod, m L^2/12) needs the rocket's "
                        f"length, m (or give inertia_kg_m2, kg m^2)")
    if len(problems) > n0:
        return None
    return StabilitySpec(margin, cn, length, inertia)
