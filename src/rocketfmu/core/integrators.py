"""Explicit Runge-Kutta methods as data: Butcher tableaux as class attributes.

One stepping mechanism serves every method: a tableau is turned once, at import,
into an unrolled Python step function for the 7-component state of both frames (and the
13 components of a state with attitude)
(like scipy's ``rk.py`` keeps A, B, C, E as class attributes, but without numpy,
because this core travels inside the FMU to hosts that may not have numpy).

A step function has the signature ``step(f, t, y, h, p, k1) -> (y_new, k_last, err)``
where ``f(t, y, p) -> dy`` is the equation of motion, ``k1 = f(t, y, p)``, ``k_last``
is ``f(t + h, y_new, p)`` for FSAL methods (else None), and ``err`` is the tuple of
embedded error estimates (None for methods without one).
"""

from __future__ import annotations

from fractions import Fraction as _F

N_STATE = 7  # see core.model: 5 planar components, then the cross-range pair
N_STATE_ATTITUDE = 13  # core.model.N_STATE_ATTITUDE: the 7, then the axis and its angular velocity


def _compile(name: str, a, b, c, e, fsal: bool, n: int = N_STATE):
    """Generate the unrolled step function of a tableau for an n-component state (zero
    coefficients are skipped)."""
    s = len(b)
    comps = range(n)
    lines = ["def step(f, t, y, h, p, k1):"]
    lines.append("    " + ", ".join(f"y{j}" for j in comps) + " = y")
    lines.append("    " + ", ".join(f"k0_{j}" for j in comps) + " = k1")

    def combo(coeffs, j):
        terms = [f"{float(cf)!r}*k{l}_{j}" for l, cf in enumerate(coeffs) if cf != 0]
        return f"y{j} + h*(" + " + ".join(terms) + ")" if terms else f"y{j}"

    for i in range(1, s):
        args = ", ".join(combo(a[i], j) for j in comps)
        lines.append(f"    k{i} = f(t + {float(c[i])!r}*h, ({args}), p)")
        lines.append("    " + ", ".join(f"k{i}_{j}" for j in comps) + f" = k{i}")
    ynew = ", ".join(combo(b, j) for j in comps)
    lines.append(f"    yn = ({ynew})")
    if fsal:
        last = "k_last = f(t + h, yn, p)"
        lines.append("    " + last)
        lines.append("    " + ", ".join(f"k{s}_{j}" for j in comps) + " = k_last")
    else:
        lines.append("    k_last = None")
    if e is not None:
        def err(j):
            terms = [f"{float(cf)!r}*k{l}_{j}" for l, cf in enumerate(e) if cf != 0]
            return "h*(" + " + ".join(terms) + ")"
        lines.append("    err = (" + ", ".join(err(j) for j in comps) + ")")
    else:
        lines.append("    err = None")
    lines.append("    return yn, k_last, err")
    namespace: dict = {}
    exec(compile("\n".join(lines), f"<rocketfmu {name} step>", "exec"), namespace)
    return namespace["step"]


class RungeKuttaMethod:
    """An explicit Runge-Kutta method defined by its Butcher tableau (class attributes)."""

    name: str = ""
    order: int = 0
    error_order: int | None = None  # order of the embedded estimate, for step-size control
    adaptive: bool = False
    fsal: bool = False
    A: tuple = ()
    B: tuple = ()
    C: tuple = ()
    E: tuple | None = None  # B - B_hat, per stage (FSAL: one more stage than B)

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls.step = staticmethod(_compile(cls.name, cls.A, cls.B, cls.C, cls.E, cls.fsal))
        #: The same step for a state with attitude (13 components).
        cls.step_attitude = staticmethod(_compile(cls.name, cls.A, cls.B, cls.C, cls.E, cls.fsal, N_STATE_ATTITUDE))


class Euler(RungeKuttaMethod):
    """Forward Euler, first order, fixed step (the thesis' Angle_Tests_XY/PP scripts)."""

    name = "euler"
    order = 1
    A = ((),)
    B = (1,)
    C = (0,)


class RK4(RungeKuttaMethod):
    """Classic fourth-order Runge-Kutta, fixed step."""

    name = "rk4"
    order = 4
    A = ((), (_F(1, 2),), (0, _F(1, 2)), (0, 0, 1))
    B = (_F(1, 6), _F(1, 3), _F(1, 3), _F(1, 6))
    C = (0, _F(1, 2), _F(1, 2), 1)


class DormandPrince45(RungeKuttaMethod):
    """Dormand-Prince 5(4) with FSAL and embedded error estimate, as MATLAB ode45 (thesis eq. 3.18).

    Coefficients: Dormand & Prince (1980), also scipy.integrate RK45.
    """

    name = "rk45"
    order = 5
    error_order = 4
    adaptive = True
    fsal = True
    A = (
        (),
        (_F(1, 5),),
        (_F(3, 40), _F(9, 40)),
        (_F(44, 45), _F(-56, 15), _F(32, 9)),
        (_F(19372, 6561), _F(-25360, 2187), _F(64448, 6561), _F(-212, 729)),
        (_F(9017, 3168), _F(-355, 33), _F(46732, 5247), _F(49, 176), _F(-5103, 18656)),
    )
    B = (_F(35, 384), 0, _F(500, 1113), _F(125, 192), _F(-2187, 6784), _F(11, 84))
    C = (0, _F(1, 5), _F(3, 10), _F(4, 5), _F(8, 9), 1)
    # E = B - B_hat with B_hat the 4th-order weights (7 stages, the 7th is the FSAL stage).
    E = (_F(71, 57600), 0, _F(-71, 16695), _F(71, 1920), _F(-17253, 339200), _F(22, 525), _F(-1, 40))


METHODS: dict[str, type[RungeKuttaMethod]] = {m.name: m for m in (Euler, RK4, DormandPrince45)}
