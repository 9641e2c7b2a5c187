/*
 * Optional compiled kernel of the flight model: the same force function, frame
 * derivatives and Runge-Kutta step as core/model.py and core/integrators.py,
 * statement for statement, so results agree with the pure-Python core to
 * rounding (tests/unit/test_kernel.py checks it).  The Python files are the
 * reference and the documentation; this file only makes them fast.  Constants
 * and Butcher tableaux are not written here: Python hands them over once
 * (configure / set_tableau), so they have a single source.
 *
 * Without a C compiler the package works the same, in pure Python.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

/* ---- constants from core/atmosphere.py and core/model.py (configure()) ---- */
static double G0, RE, R0, T0, INV_T0, P0_RHO, A_K, TROPO_EXP, G_OVER_R, RHO_K, V_HOLD;
static int NLAYERS = 0;
static double LHB[16], LLB[16], LTB[16], LPB[16], LEXPO[16];

/* ---- tableaux from core/integrators.py (set_tableau()) ---- */
#define MAXS 8
typedef struct {
    int s, fsal, has_e, set;
    double a[MAXS][MAXS], b[MAXS], c[MAXS], e[MAXS + 1];
} Tableau;
static Tableau TAB[4];

/* state components (core/model.py N_STATE): 5 planar, then the cross-range pair */
#define NS 7

typedef struct {
    PyObject_HEAD
    int on_rail, nm, nd, const_g, drag_on, na, thrust_air, nz;
    double *mt, *mf, *dm, *dc, *dz; /* dz: altitudes (m AGL) of 2-D Cd rows, nz of them (0: 1-D) */
    double t_ig, thrust_scale, ppi, cd_scale, area, cda, wind, site, c0, s0, windc;
    /* atmosphere table (FlightModel.plane_atmosphere), na = 0 without one */
    double az0, ainv, alast, aratio;
    double *arho, *aa, *awx, *awc;
} Kernel;

static void atmosphere(double z, double *rho, double *a)
{
    double h = R0 * z / (R0 + z), t, p;
    int i;
    if (0.0 <= h && h < 11000.0) {
        t = T0 - 0.0065 * h;
        *rho = P0_RHO * pow(t * INV_T0, TROPO_EXP) / t;
        *a = sqrt(A_K * t);
        return;
    }
    i = NLAYERS - 1;
    while (i > 0 && h < LHB[i]) i--;
    if (LLB[i] == 0.0) {
        t = LTB[i];
        p = LPB[i] * exp(-G_OVER_R * (h - LHB[i]) / t);
    } else {
        t = LTB[i] + LLB[i] * (h - LHB[i]);
        p = LPB[i] * pow(LTB[i] / t, LEXPO[i]);
    }
    *rho = p * RHO_K / t;
    *a = sqrt(A_K * t);
}

static Py_ssize_t bisect_right(const double *xs, int n, double x)
{
    Py_ssize_t lo = 0, hi = n;
    while (lo < hi) {
        Py_ssize_t mid = (lo + hi) / 2;
        if (x < xs[mid]) hi = mid; else lo = mid + 1;
    }
    return lo;
}

/* Cd of a 2-D table at a Mach number and an altitude h (m AGL): core/model.py _cd_rows */
static double cd_rows(const Kernel *k, double mach, double h)
{
    int nm = k->nd, j, r, o;
    double fm, fz, lo, hi;
    if (mach <= k->dm[0]) { j = 0; fm = 0.0; }
    else if (mach >= k->dm[nm - 1]) { j = nm - 1; fm = 0.0; }
    else { j = (int)bisect_right(k->dm, nm, mach) - 1; fm = (mach - k->dm[j]) / (k->dm[j + 1] - k->dm[j]); }
    if (h <= k->dz[0]) { r = 0; fz = 0.0; }
    else if (h >= k->dz[k->nz - 1]) { r = k->nz - 1; fz = 0.0; }
    else { r = (int)bisect_right(k->dz, k->nz, h) - 1; fz = (h - k->dz[r]) / (k->dz[r + 1] - k->dz[r]); }
    o = r * nm + j;
    lo = fm != 0.0 ? k->dc[o] + (k->dc[o + 1] - k->dc[o]) * fm : k->dc[o];
    if (fz == 0.0) return lo;
    o += nm;
    hi = fm != 0.0 ? k->dc[o] + (k->dc[o + 1] - k->dc[o]) * fm : k->dc[o];
    return lo + (hi - lo) * fz;
}

/* forces(): out = ax, ay, mdot, thrust, cd, mach, q, ac (core/model.py forces) */
static void forces(const Kernel *k, double t, double m, double vx, double vy, double vc, double h, double *out)
{
    double thrust, mdot, f, z, g, r, vax, vac, va, mach, cd, q, kk, rho, a, fi = 0.0;
    Py_ssize_t ai = 0;
    if (k->nm) {
        double tau = t - k->t_ig;
        const double *mt = k->mt, *mf = k->mf;
        if (tau < mt[0] || tau > mt[k->nm - 1]) {
            f = 0.0;
        } else if (k->nm == 2) {
            f = mf[0] + (mf[1] - mf[0]) * (tau - mt[0]) / (mt[1] - mt[0]);
        } else {
            Py_ssize_t i = bisect_right(mt, k->nm, tau);
            if (i >= k->nm) f = mf[k->nm - 1];
            else f = mf[i - 1] + (mf[i] - mf[i - 1]) * (tau - mt[i - 1]) / (mt[i] - mt[i - 1]);
        }
        thrust = f * k->thrust_scale;
        mdot = f * k->ppi;
    } else {
        thrust = mdot = 0.0;
    }
    z = k->site + h;
    if (k->const_g) {
        g = G0;
    } else {
        r = RE / (RE + z);
        g = G0 * r * r;
    }
    if (!k->na) {
        vax = vx - k->wind;
        vac = vc - k->windc;
    } else {
        double sidx = (z - k->az0) * k->ainv;
        if (sidx >= k->alast) ai = -1;
        else if (sidx > 0.0) { ai = (Py_ssize_t)sidx; fi = sidx - (double)ai; }
        else { ai = 0; fi = 0.0; }
        if (ai >= 0) {
            double w0 = k->awx[ai];
            vax = vx - k->wind - (w0 + (k->awx[ai + 1] - w0) * fi);
            w0 = k->awc[ai];
            vac = vc - k->windc - (w0 + (k->awc[ai + 1] - w0) * fi);
        } else {
            vax = vx - k->wind;
            vac = vc - k->windc;
        }
    }
    va = sqrt(vax * vax + vy * vy + vac * vac);
    if (k->drag_on) {
        if (!k->na) atmosphere(z, &rho, &a);
        else if (ai >= 0) {
            double r0 = k->arho[ai], a0 = k->aa[ai];
            rho = r0 + (k->arho[ai + 1] - r0) * fi;
            a = a0 + (k->aa[ai + 1] - a0) * fi;
        } else {
            atmosphere(z, &rho, &a);
            rho *= k->aratio;
        }
        mach = va / a;
        if (k->nz > 0) cd = cd_rows(k, mach, h);
        else if (mach <= k->dm[0]) cd = k->dc[0];
        else if (mach >= k->dm[k->nd - 1]) cd = k->dc[k->nd - 1];
        else {
            Py_ssize_t i = bisect_right(k->dm, k->nd, mach);
            double m0 = k->dm[i - 1];
            cd = k->dc[i - 1] + (k->dc[i] - k->dc[i - 1]) * (mach - m0) / (k->dm[i] - m0);
        }
        cd *= k->cd_scale;
        q = 0.5 * rho * va * va;
        kk = va > 0.0 ? q * (cd * k->area + k->cda) / (m * va) : 0.0;
    } else {
        mach = cd = q = kk = 0.0;
    }
    out[2] = mdot; out[3] = thrust; out[4] = cd; out[5] = mach; out[6] = q;
    if (k->on_rail) {
        double c0 = k->c0, s0 = k->s0;
        double a_along = thrust / m - kk * (vax * c0 + vy * s0) - g * s0;
        if (a_along < 0.0 && vx * c0 + vy * s0 <= 0.0) a_along = 0.0;
        out[0] = a_along * c0; out[1] = a_along * s0; out[7] = 0.0;
        return;
    }
    if (thrust != 0.0) {
        double vg = k->thrust_air ? va : sqrt(vx * vx + vy * vy + vc * vc);
        if (vg > 0.0) {
            double tm = thrust / (m * vg);
            if (k->thrust_air) {
                out[0] = tm * vax - kk * vax; out[1] = tm * vy - kk * vy - g; out[7] = tm * vac - kk * vac;
            } else {
                out[0] = tm * vx - kk * vax; out[1] = tm * vy - kk * vy - g; out[7] = tm * vc - kk * vac;
            }
        } else {
            out[0] = thrust / m * k->c0; out[1] = thrust / m * k->s0 - g; out[7] = 0.0;
        }
        return;
    }
    out[0] = -kk * vax; out[1] = -kk * vy - g; out[7] = -kk * vac;
}

/* frame 0 = xy, 1 = pp (core/model.py derivatives_xy / derivatives_pp) */
static void deriv(const Kernel *k, int frame, double t, const double *y, double *dy, double *fr)
{
    if (frame == 0) {
        forces(k, t, y[4], y[0], y[1], y[5], y[3], fr);
        dy[0] = fr[0]; dy[1] = fr[1]; dy[2] = y[0]; dy[3] = y[1]; dy[4] = -fr[2]; dy[5] = fr[7]; dy[6] = y[5];
    } else {
        double speed = y[0], c = cos(y[1]), s = sin(y[1]), cp = cos(y[5]), sp = sin(y[5]);
        double vh = speed * c, vx = vh * cp, vc = vh * sp, vy = speed * s, ax, ay, ac, ah;
        forces(k, t, y[4], vx, vy, vc, y[3], fr);
        ax = fr[0]; ay = fr[1]; ac = fr[7];
        ah = ax * cp + ac * sp;
        dy[0] = ah * c + ay * s;
        if (k->on_rail) {
            dy[1] = 0.0; dy[5] = 0.0;
        } else {
            dy[1] = (-V_HOLD < speed && speed < V_HOLD) ? 0.0 : (ay * c - ah * s) / speed;
            dy[5] = (-V_HOLD < vh && vh < V_HOLD) ? 0.0 : (ac * cp - ax * sp) / vh;
        }
        dy[2] = vx; dy[3] = vy; dy[4] = -fr[2]; dy[6] = vc;
    }
}

static int readns(PyObject *seq, double *out)
{
    PyObject *fast = PySequence_Fast(seq, "state must be a sequence of 7 floats");
    Py_ssize_t i;
    if (!fast) return -1;
    if (PySequence_Fast_GET_SIZE(fast) != NS) {
        Py_DECREF(fast);
        PyErr_SetString(PyExc_ValueError, "state must have 7 components");
        return -1;
    }
    for (i = 0; i < NS; i++) {
        out[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(fast, i));
        if (out[i] == -1.0 && PyErr_Occurred()) { Py_DECREF(fast); return -1; }
    }
    Py_DECREF(fast);
    return 0;
}

static PyObject *tuple_n(const double *v, int n)
{
    PyObject *t = PyTuple_New(n);
    int i;
    if (!t) return NULL;
    for (i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (!f) { Py_DECREF(t); return NULL; }
        PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

static int read_array(PyObject *seq, double **out, int *n)
{
    PyObject *fast = PySequence_Fast(seq, "expected a sequence of floats");
    Py_ssize_t i, len;
    if (!fast) return -1;
    len = PySequence_Fast_GET_SIZE(fast);
    *n = (int)len;
    *out = len ? PyMem_Malloc(sizeof(double) * len) : NULL;
    if (len && !*out) { Py_DECREF(fast); PyErr_NoMemory(); return -1; }
    for (i = 0; i < len; i++) {
        (*out)[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(fast, i));
        if ((*out)[i] == -1.0 && PyErr_Occurred()) { Py_DECREF(fast); return -1; }
    }
    Py_DECREF(fast);
    return 0;
}

static void Kernel_dealloc(Kernel *self)
{
    PyMem_Free(self->mt); PyMem_Free(self->mf); PyMem_Free(self->dm); PyMem_Free(self->dc); PyMem_Free(self->dz);
    PyMem_Free(self->arho); PyMem_Free(self->aa); PyMem_Free(self->awx); PyMem_Free(self->awc);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* Kernel(params): params is core.model.Params (22 fields, in its order; the last, inputs, unused) */
static int Kernel_init(Kernel *self, PyObject *args, PyObject *kwds)
{
    PyObject *p, *fast;
    int nf;
    if (!PyArg_ParseTuple(args, "O", &p)) return -1;
    fast = PySequence_Fast(p, "params must be a sequence");
    if (!fast) return -1;
    if (PySequence_Fast_GET_SIZE(fast) != 22) {
        Py_DECREF(fast);
        PyErr_SetString(PyExc_ValueError, "params must have 22 fields");
        return -1;
    }
#define ITEM(i) PySequence_Fast_GET_ITEM(fast, i)
#define DBL(i, dst) do { dst = PyFloat_AsDouble(ITEM(i)); if (dst == -1.0 && PyErr_Occurred()) goto fail; } while (0)
    self->on_rail = PyObject_IsTrue(ITEM(0));
    if (read_array(ITEM(1), &self->mt, &self->nm) < 0) goto fail;
    if (read_array(ITEM(2), &self->mf, &nf) < 0) goto fail;
    if (nf != self->nm) { PyErr_SetString(PyExc_ValueError, "motor knots differ in length"); goto fail; }
    DBL(3, self->t_ig); DBL(4, self->thrust_scale); DBL(5, self->ppi);
    if (read_array(ITEM(6), &self->dm, &self->nd) < 0) goto fail;
    if (read_array(ITEM(7), &self->dc, &nf) < 0) goto fail;
    if (read_array(ITEM(20), &self->dz, &self->nz) < 0) goto fail;
    if (self->nd < 1 || nf != self->nd * (self->nz > 0 ? self->nz : 1)) {
        PyErr_SetString(PyExc_ValueError, "drag table malformed");
        goto fail;
    }
    DBL(8, self->cd_scale); DBL(9, self->area); DBL(10, self->cda); DBL(11, self->wind);
    DBL(12, self->site); DBL(13, self->c0); DBL(14, self->s0);
    self->const_g = PyObject_IsTrue(ITEM(15));
    self->drag_on = PyObject_IsTrue(ITEM(16));
    DBL(17, self->windc);
    self->thrust_air = PyObject_IsTrue(ITEM(19));
    self->na = 0;
    if (ITEM(18) != Py_None) {
        /* (z0, 1/dz, last index, density, sound speed, wind along, wind cross, ratio above) */
        PyObject *atm = ITEM(18);
        int n1, n2, n3, n4;
        if (!PyTuple_Check(atm) || PyTuple_GET_SIZE(atm) != 8) {
            PyErr_SetString(PyExc_ValueError, "atmosphere table must be an 8-tuple");
            goto fail;
        }
        self->az0 = PyFloat_AsDouble(PyTuple_GET_ITEM(atm, 0));
        self->ainv = PyFloat_AsDouble(PyTuple_GET_ITEM(atm, 1));
        self->alast = PyFloat_AsDouble(PyTuple_GET_ITEM(atm, 2));
        self->aratio = PyFloat_AsDouble(PyTuple_GET_ITEM(atm, 7));
        if (PyErr_Occurred()) goto fail;
        if (read_array(PyTuple_GET_ITEM(atm, 3), &self->arho, &n1) < 0 ||
            read_array(PyTuple_GET_ITEM(atm, 4), &self->aa, &n2) < 0 ||
            read_array(PyTuple_GET_ITEM(atm, 5), &self->awx, &n3) < 0 ||
            read_array(PyTuple_GET_ITEM(atm, 6), &self->awc, &n4) < 0) goto fail;
        if (n1 < 2 || n1 != n2 || n1 != n3 || n1 != n4 || (double)(n1 - 1) != self->alast) {
            PyErr_SetString(PyExc_ValueError, "atmosphere table columns malformed");
            goto fail;
        }
        self->na = n1;
    }
#undef DBL
#undef ITEM
    Py_DECREF(fast);
    return 0;
fail:
    Py_DECREF(fast);
    return -1;
}

/* deriv(frame, t, y) -> (dy, forces) */
static PyObject *Kernel_deriv(Kernel *self, PyObject *args)
{
    int frame;
    double t, y[NS], dy[NS], fr[8];
    PyObject *ys, *a, *b, *res;
    if (!PyArg_ParseTuple(args, "idO", &frame, &t, &ys)) return NULL;
    if (readns(ys, y) < 0) return NULL;
    deriv(self, frame, t, y, dy, fr);
    a = tuple_n(dy, NS);
    b = tuple_n(fr, 8);
    if (!a || !b) { Py_XDECREF(a); Py_XDECREF(b); return NULL; }
    res = PyTuple_Pack(2, a, b);
    Py_DECREF(a); Py_DECREF(b);
    return res;
}

/* step(method, frame, t, y, h, k1[, rtol, atol]) -> (y_new, k_last | None, err | None)
 * With rtol and atol (FSAL methods), (y_new, k_last, norm, forces_at_y_new): norm is the
 * RMS error norm of stepper._error_norm, sqrt(mean((err / (atol + rtol max(|y|, |y_new|)))^2)) over the
 * 5 planar quantities, each cross-range component joined to its partner as a vector. */
static PyObject *Kernel_step(Kernel *self, PyObject *args)
{
    int method, frame, i, j, l;
    double t, h, y[NS], k[MAXS + 1][NS], yi[NS], yn[NS], fr[8], err[NS], rtol = -1.0, atol = -1.0;
    PyObject *ys, *k1s, *a = NULL, *b = NULL, *c = NULL, *res;
    const Tableau *tb;
    if (!PyArg_ParseTuple(args, "iidOdO|dd", &method, &frame, &t, &ys, &h, &k1s, &rtol, &atol)) return NULL;
    if (method < 0 || method > 3 || !TAB[method].set) {
        PyErr_SetString(PyExc_ValueError, "unknown method");
        return NULL;
    }
    tb = &TAB[method];
    if (readns(ys, y) < 0 || readns(k1s, k[0]) < 0) return NULL;
    for (i = 1; i < tb->s; i++) {
        for (j = 0; j < NS; j++) {
            double acc = 0.0;
            int any = 0;
            for (l = 0; l < i; l++) if (tb->a[i][l] != 0.0) { acc += tb->a[i][l] * k[l][j]; any = 1; }
            yi[j] = any ? y[j] + h * acc : y[j];
        }
        deriv(self, frame, t + tb->c[i] * h, yi, k[i], fr);
    }
    for (j = 0; j < NS; j++) {
        double acc = 0.0;
        for (l = 0; l < tb->s; l++) if (tb->b[l] != 0.0) acc += tb->b[l] * k[l][j];
        yn[j] = y[j] + h * acc;
    }
    a = tuple_n(yn, NS);
    if (!a) return NULL;
    if (tb->fsal) {
        deriv(self, frame, t + h, yn, k[tb->s], fr);
        b = tuple_n(k[tb->s], NS);
    } else {
        b = Py_None; Py_INCREF(b);
    }
    if (tb->has_e) {
        int ns = tb->s + (tb->fsal ? 1 : 0);
        for (j = 0; j < NS; j++) {
            double acc = 0.0;
            for (l = 0; l < ns; l++) if (tb->e[l] != 0.0) acc += tb->e[l] * k[l][j];
            err[j] = h * acc;
        }
        if (rtol >= 0.0) {
            double norm = 0.0, e5[5], a5[5], b5[5];
            int jp = frame == 0 ? 0 : 1;
            for (j = 0; j < 5; j++) { e5[j] = err[j]; a5[j] = y[j]; b5[j] = yn[j]; }
            e5[jp] = hypot(err[jp], err[5]); a5[jp] = hypot(y[jp], y[5]); b5[jp] = hypot(yn[jp], yn[5]);
            e5[2] = hypot(err[2], err[6]); a5[2] = hypot(y[2], y[6]); b5[2] = hypot(yn[2], yn[6]);
            if (y[5] != 0.0 || y[6] != 0.0 || yn[5] != 0.0 || yn[6] != 0.0) {
                /* cross-range motion: positions against the distance from the pad (stepper._error_norm) */
                a5[2] = hypot(a5[2], y[3]); b5[2] = hypot(b5[2], yn[3]);
                if (jp == 0) { a5[0] = hypot(a5[0], y[1]); b5[0] = hypot(b5[0], yn[1]); }
            }
            for (j = 0; j < 5; j++) {
                double ay = fabs(a5[j]), ab = fabs(b5[j]);
                double sc = atol + rtol * (ay > ab ? ay : ab);
                norm += (e5[j] / sc) * (e5[j] / sc);
            }
            c = PyFloat_FromDouble(sqrt(norm / 5.0));
        } else {
            c = tuple_n(err, NS);
        }
    } else {
        c = Py_None; Py_INCREF(c);
    }
    if (!b || !c) { Py_DECREF(a); Py_XDECREF(b); Py_XDECREF(c); return NULL; }
    if (tb->fsal && rtol >= 0.0) {
        /* the forces at the new state come free with the FSAL stage: hand them out too */
        PyObject *d = tuple_n(fr, 8);
        if (!d) { Py_DECREF(a); Py_DECREF(b); Py_DECREF(c); return NULL; }
        res = PyTuple_Pack(4, a, b, c, d);
        Py_DECREF(d);
    } else {
        res = PyTuple_Pack(3, a, b, c);
    }
    Py_DECREF(a); Py_DECREF(b); Py_DECREF(c);
    return res;
}

static PyMethodDef Kernel_methods[] = {
    {"deriv", (PyCFunction)Kernel_deriv, METH_VARARGS, "deriv(frame, t, y) -> (dy, forces)"},
    {"step", (PyCFunction)Kernel_step, METH_VARARGS, "step(method, frame, t, y, h, k1) -> (y_new, k_last, err)"},
    {NULL}
};

static PyTypeObject KernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rocketfmu.core._kernel.Kernel",
    .tp_basicsize = sizeof(Kernel),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Kernel_init,
    .tp_dealloc = (destructor)Kernel_dealloc,
    .tp_methods = Kernel_methods,
    .tp_doc = "Compiled forces/derivatives/steps for one Params",
};

/* configure(G0, RE, R0, T0, INV_T0, P0_RHO, A_K, TROPO_EXP, G_OVER_R, RHO_K, V_HOLD, layers) */
static PyObject *configure(PyObject *mod, PyObject *args)
{
    PyObject *layers, *fast;
    Py_ssize_t i, n;
    if (!PyArg_ParseTuple(args, "dddddddddddO", &G0, &RE, &R0, &T0, &INV_T0, &P0_RHO, &A_K, &TROPO_EXP,
                          &G_OVER_R, &RHO_K, &V_HOLD, &layers))
        return NULL;
    fast = PySequence_Fast(layers, "layers must be a sequence");
    if (!fast) return NULL;
    n = PySequence_Fast_GET_SIZE(fast);
    if (n < 1 || n > 16) { Py_DECREF(fast); PyErr_SetString(PyExc_ValueError, "1 to 16 layers"); return NULL; }
    for (i = 0; i < n; i++) {
        PyObject *row = PySequence_Fast_GET_ITEM(fast, i);
        if (!PyArg_ParseTuple(row, "ddddd", &LHB[i], &LLB[i], &LTB[i], &LPB[i], &LEXPO[i])) {
            Py_DECREF(fast);
            return NULL;
        }
    }
    NLAYERS = (int)n;
    Py_DECREF(fast);
    Py_RETURN_NONE;
}

/* set_tableau(method_id, A rows, B, C, E or None, fsal) */
static PyObject *set_tableau(PyObject *mod, PyObject *args)
{
    int id, fsal, i, j, n;
    PyObject *A, *B, *C, *E;
    double *v;
    if (!PyArg_ParseTuple(args, "iOOOOp", &id, &A, &B, &C, &E, &fsal)) return NULL;
    if (id < 0 || id > 3) { PyErr_SetString(PyExc_ValueError, "method id 0..3"); return NULL; }
    memset(&TAB[id], 0, sizeof(Tableau));
    if (read_array(B, &v, &n) < 0) return NULL;
    if (n < 1 || n > MAXS) { PyMem_Free(v); PyErr_SetString(PyExc_ValueError, "1..8 stages"); return NULL; }
    TAB[id].s = n;
    for (i = 0; i < n; i++) TAB[id].b[i] = v[i];
    PyMem_Free(v);
    if (read_array(C, &v, &n) < 0) return NULL;
    for (i = 0; i < n && i < MAXS; i++) TAB[id].c[i] = v[i];
    PyMem_Free(v);
    for (i = 0; i < TAB[id].s; i++) {
        PyObject *row = PySequence_GetItem(A, i);
        if (!row) return NULL;
        if (read_array(row, &v, &n) < 0) { Py_DECREF(row); return NULL; }
        Py_DECREF(row);
        for (j = 0; j < n && j < MAXS; j++) TAB[id].a[i][j] = v[j];
        PyMem_Free(v);
    }
    if (E != Py_None) {
        if (read_array(E, &v, &n) < 0) return NULL;
        for (i = 0; i < n && i <= MAXS; i++) TAB[id].e[i] = v[i];
        PyMem_Free(v);
        TAB[id].has_e = 1;
    }
    TAB[id].fsal = fsal;
    TAB[id].set = 1;
    Py_RETURN_NONE;
}

static PyMethodDef module_methods[] = {
    {"configure", configure, METH_VARARGS, "hand over the model constants and atmosphere layers"},
    {"set_tableau", set_tableau, METH_VARARGS, "hand over a Butcher tableau"},
    {NULL}
};

static struct PyModuleDef moduledef = {
    PyModuleDef_HEAD_INIT, "_kernel", "Compiled kernel of rocketfmu's flight model (optional).", -1,
    module_methods
};

PyMODINIT_FUNC PyInit__kernel(void)
{
    PyObject *m;
    if (PyType_Ready(&KernelType) < 0) return NULL;
    m = PyModule_Create(&moduledef);
    if (!m) return NULL;
    Py_INCREF(&KernelType);
    if (PyModule_AddObject(m, "Kernel", (PyObject *)&KernelType) < 0) {
        Py_DECREF(&KernelType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
