/*
 * Optional compiled kernel of the flight model: the CPython front of the plain-C physics in
 * core/native/rkcore.c (the same force function, frame derivatives, Runge-Kutta step, event search
 * and runs of plain steps as core/model.py, core/integrators.py and core/stepper.py, statement for
 * statement; tests/unit/test_kernel.py checks it).  The native FMU builds the same rkcore.c.
 * Constants and Butcher tableaux are not written in C: Python hands them over once
 * (configure / set_tableau), so they have a single source.
 *
 * Without a C compiler the package works the same, in pure Python.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include "native/rkcore.h"
#include "native/rkdata.h"
#include "native/rkflight.h"
#include "native/rkrecovery.h"
#include "native/rkbrake.h"

/* constants and tableaux from core/atmosphere.py, core/model.py, core/integrators.py (configure(),
 * set_tableau()): one block for the process, read by every kernel */
static RkConst CONST;
#define TAB CONST.tab
#define NSA RK_NSA
#define MAXS RK_MAXS

typedef struct {
    PyObject_HEAD
    RkParams p;
    /* the arrays p borrows, owned here */
    double *mt, *mf, *dm, *dc, *dz, *arho, *aa, *awx, *awc, *amach, *as0, *as1, *as2, *bl, *bm, *bc;
} Kernel;

/* a state (or a derivative) of n components */
static int readns(PyObject *seq, double *out, int n)
{
    PyObject *fast = PySequence_Fast(seq, "state must be a sequence of floats");
    Py_ssize_t i;
    if (!fast) return -1;
    if (PySequence_Fast_GET_SIZE(fast) != n) {
        Py_DECREF(fast);
        PyErr_Format(PyExc_ValueError, "state must have %d components, not %zd", n, PySequence_Fast_GET_SIZE(fast));
        return -1;
    }
    for (i = 0; i < n; i++) {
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
    PyMem_Free(self->amach); PyMem_Free(self->as0); PyMem_Free(self->as1); PyMem_Free(self->as2);
    PyMem_Free(self->bl); PyMem_Free(self->bm); PyMem_Free(self->bc);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* Kernel(params[, ns]): params is core.model.Params (22, 23 or 24 fields, in its order; inputs, the
 * 22nd, unused); ns: the state's length, 7 (the point mass: att unused) or 13 (with attitude: the 23rd
 * field, att, None while the axis is held, else Attitude.params()); the 24th, brake: None (no air
 * brakes, or closed) or AirbrakeDrag.params(level) (level knots, Mach knots, Cd rows, A_brake m^2,
 * override, level) */
static int Kernel_init(Kernel *self, PyObject *args, PyObject *kwds)
{
    PyObject *p, *fast;
    int nf, ns = RK_NS;
    Py_ssize_t nfields;
    if (!PyArg_ParseTuple(args, "O|i", &p, &ns)) return -1;
    if (ns != RK_NS && ns != RK_NSA) {
        PyErr_Format(PyExc_ValueError, "state length %d: 7 (point mass) or 13 (with attitude)", ns);
        return -1;
    }
    fast = PySequence_Fast(p, "params must be a sequence");
    if (!fast) return -1;
    nfields = PySequence_Fast_GET_SIZE(fast);
    if (nfields < 22 || nfields > 24) {
        Py_DECREF(fast);
        PyErr_SetString(PyExc_ValueError, "params must have 22, 23 or 24 fields");
        return -1;
    }
    self->p.ns = ns;
    self->p.has_att = 0;
    self->p.has_brake = 0;
    self->p.nbl = self->p.nbm = self->p.brake_override = 0;
    self->p.brake_area = self->p.brake_level = 0.0;
#define ITEM(i) PySequence_Fast_GET_ITEM(fast, i)
#define DBL(i, dst) do { dst = PyFloat_AsDouble(ITEM(i)); if (dst == -1.0 && PyErr_Occurred()) goto fail; } while (0)
    self->p.on_rail = PyObject_IsTrue(ITEM(0));
    if (read_array(ITEM(1), &self->mt, &self->p.nm) < 0) goto fail;
    if (read_array(ITEM(2), &self->mf, &nf) < 0) goto fail;
    if (nf != self->p.nm) { PyErr_SetString(PyExc_ValueError, "motor knots differ in length"); goto fail; }
    DBL(3, self->p.t_ig); DBL(4, self->p.thrust_scale); DBL(5, self->p.ppi);
    if (read_array(ITEM(6), &self->dm, &self->p.nd) < 0) goto fail;
    if (read_array(ITEM(7), &self->dc, &nf) < 0) goto fail;
    if (read_array(ITEM(20), &self->dz, &self->p.nz) < 0) goto fail;
    if (self->p.nd < 1 || nf != self->p.nd * (self->p.nz > 0 ? self->p.nz : 1)) {
        PyErr_SetString(PyExc_ValueError, "drag table malformed");
        goto fail;
    }
    DBL(8, self->p.cd_scale); DBL(9, self->p.area); DBL(10, self->p.cda); DBL(11, self->p.wind);
    DBL(12, self->p.site); DBL(13, self->p.c0); DBL(14, self->p.s0);
    self->p.const_g = PyObject_IsTrue(ITEM(15));
    self->p.drag_on = PyObject_IsTrue(ITEM(16));
    DBL(17, self->p.windc);
    self->p.thrust_air = PyObject_IsTrue(ITEM(19));
    self->p.na = 0;
    if (ITEM(18) != Py_None) {
        /* (z0, 1/dz, last index, density, sound speed, wind along, wind cross, ratio above) */
        PyObject *atm = ITEM(18);
        int n1, n2, n3, n4;
        if (!PyTuple_Check(atm) || PyTuple_GET_SIZE(atm) != 8) {
            PyErr_SetString(PyExc_ValueError, "atmosphere table must be an 8-tuple");
            goto fail;
        }
        self->p.az0 = PyFloat_AsDouble(PyTuple_GET_ITEM(atm, 0));
        self->p.ainv = PyFloat_AsDouble(PyTuple_GET_ITEM(atm, 1));
        self->p.alast = PyFloat_AsDouble(PyTuple_GET_ITEM(atm, 2));
        self->p.aratio = PyFloat_AsDouble(PyTuple_GET_ITEM(atm, 7));
        if (PyErr_Occurred()) goto fail;
        if (read_array(PyTuple_GET_ITEM(atm, 3), &self->arho, &n1) < 0 ||
            read_array(PyTuple_GET_ITEM(atm, 4), &self->aa, &n2) < 0 ||
            read_array(PyTuple_GET_ITEM(atm, 5), &self->awx, &n3) < 0 ||
            read_array(PyTuple_GET_ITEM(atm, 6), &self->awc, &n4) < 0) goto fail;
        if (n1 < 2 || n1 != n2 || n1 != n3 || n1 != n4 || (double)(n1 - 1) != self->p.alast) {
            PyErr_SetString(PyExc_ValueError, "atmosphere table columns malformed");
            goto fail;
        }
        self->p.na = n1;
    }
    if (ns == RK_NSA && nfields >= 23 && ITEM(22) != Py_None) {
        /* Attitude.params(): (mach, S0, S1, S2, A_ref, m_dry, m_dry x_dry, J_dry, x_prop, k_prop + x_prop^2) */
        PyObject *att = ITEM(22);
        int n1, n2, n3, n4;
        double v[6];
        Py_ssize_t i;
        if (!PyTuple_Check(att) || PyTuple_GET_SIZE(att) != 10) {
            PyErr_SetString(PyExc_ValueError, "attitude params must be a 10-tuple");
            goto fail;
        }
        if (read_array(PyTuple_GET_ITEM(att, 0), &self->amach, &n1) < 0 ||
            read_array(PyTuple_GET_ITEM(att, 1), &self->as0, &n2) < 0 ||
            read_array(PyTuple_GET_ITEM(att, 2), &self->as1, &n3) < 0 ||
            read_array(PyTuple_GET_ITEM(att, 3), &self->as2, &n4) < 0) goto fail;
        if (n1 < 1 || n1 != n2 || n1 != n3 || n1 != n4) {
            PyErr_SetString(PyExc_ValueError, "attitude tables malformed");
            goto fail;
        }
        for (i = 0; i < 6; i++) {
            v[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(att, 4 + i));
            if (v[i] == -1.0 && PyErr_Occurred()) goto fail;
        }
        self->p.att_n = n1;
        self->p.att_aref = v[0]; self->p.att_md = v[1]; self->p.att_m1d = v[2]; self->p.att_jd = v[3];
        self->p.att_xp = v[4]; self->p.att_kp = v[5];
        self->p.has_att = 1;
    }
    if (nfields == 24 && ITEM(23) != Py_None) {
        /* AirbrakeDrag.params(level): (level knots, Mach knots, Cd rows concatenated, A_brake, override, level) */
        PyObject *br = ITEM(23);
        int n3, ov;
        if (!PyTuple_Check(br) || PyTuple_GET_SIZE(br) != 6) {
            PyErr_SetString(PyExc_ValueError, "air brake params must be a 6-tuple");
            goto fail;
        }
        if (read_array(PyTuple_GET_ITEM(br, 0), &self->bl, &self->p.nbl) < 0 ||
            read_array(PyTuple_GET_ITEM(br, 1), &self->bm, &self->p.nbm) < 0 ||
            read_array(PyTuple_GET_ITEM(br, 2), &self->bc, &n3) < 0) goto fail;
        if (self->p.nbl < 1 || self->p.nbm < 1 || n3 != self->p.nbl * self->p.nbm) {
            PyErr_SetString(PyExc_ValueError, "air brake Cd table malformed");
            goto fail;
        }
        self->p.brake_area = PyFloat_AsDouble(PyTuple_GET_ITEM(br, 3));
        if (self->p.brake_area == -1.0 && PyErr_Occurred()) goto fail;
        ov = PyObject_IsTrue(PyTuple_GET_ITEM(br, 4));
        if (ov < 0) goto fail;
        self->p.brake_override = ov;
        self->p.brake_level = PyFloat_AsDouble(PyTuple_GET_ITEM(br, 5));
        if (self->p.brake_level == -1.0 && PyErr_Occurred()) goto fail;
        self->p.has_brake = 1;
    }
#undef DBL
#undef ITEM
    Py_DECREF(fast);
    self->p.k = &CONST;
    self->p.mt = self->mt; self->p.mf = self->mf; self->p.dm = self->dm; self->p.dc = self->dc;
    self->p.dz = self->dz; self->p.arho = self->arho; self->p.aa = self->aa; self->p.awx = self->awx;
    self->p.awc = self->awc;
    self->p.att_mach = self->amach; self->p.att_s0 = self->as0; self->p.att_s1 = self->as1;
    self->p.att_s2 = self->as2;
    self->p.bl = self->bl; self->p.bm = self->bm; self->p.bc = self->bc;
    return 0;
fail:
    Py_DECREF(fast);
    return -1;
}

/* deriv(frame, t, y) -> (dy, forces): ns components, 8 forces (10 with attitude) */
static PyObject *Kernel_deriv(Kernel *self, PyObject *args)
{
    int frame, ns = self->p.ns;
    double t, y[NSA], dy[NSA], fr[RK_NF];
    PyObject *ys, *a, *b, *res;
    if (!PyArg_ParseTuple(args, "idO", &frame, &t, &ys)) return NULL;
    if (readns(ys, y, ns) < 0) return NULL;
    rk_deriv(&self->p, frame, t, y, dy, fr);
    a = tuple_n(dy, ns);
    b = tuple_n(fr, RK_NF_OF(ns));
    if (!a || !b) { Py_XDECREF(a); Py_XDECREF(b); return NULL; }
    res = PyTuple_Pack(2, a, b);
    Py_DECREF(a); Py_DECREF(b);
    return res;
}

/* step(method, frame, t, y, h, k1[, rtol, atol]) -> (y_new, k_last | None, err | None)
 * With rtol and atol (FSAL methods), (y_new, k_last, norm, forces_at_y_new): norm is the
 * error norm of stepper._error_norm (error_norm above). */
static PyObject *Kernel_step(Kernel *self, PyObject *args)
{
    int method, frame, ns = self->p.ns;
    double t, h, y[NSA], k[MAXS + 1][NSA], yn[NSA], fr[RK_NF], err[NSA], rtol = -1.0, atol = -1.0;
    PyObject *ys, *k1s, *a = NULL, *b = NULL, *c = NULL, *res;
    const RkTableau *tb;
    if (!PyArg_ParseTuple(args, "iidOdO|dd", &method, &frame, &t, &ys, &h, &k1s, &rtol, &atol)) return NULL;
    if (method < 0 || method > 3 || !TAB[method].set) {
        PyErr_SetString(PyExc_ValueError, "unknown method");
        return NULL;
    }
    tb = &TAB[method];
    if (readns(ys, y, ns) < 0 || readns(k1s, k[0], ns) < 0) return NULL;
    rk_step(&self->p, tb, frame, t, y, h, k, yn, fr, err);
    a = tuple_n(yn, ns);
    if (!a) return NULL;
    if (tb->fsal) {
        b = tuple_n(k[tb->s], ns);
    } else {
        b = Py_None; Py_INCREF(b);
    }
    if (tb->has_e) {
        c = rtol >= 0.0 ? PyFloat_FromDouble(rk_error_norm(frame, ns, y, yn, err, rtol, atol)) : tuple_n(err, ns);
    } else {
        c = Py_None; Py_INCREF(c);
    }
    if (!b || !c) { Py_DECREF(a); Py_XDECREF(b); Py_XDECREF(c); return NULL; }
    if (tb->fsal && rtol >= 0.0) {
        /* the forces at the new state come free with the FSAL stage: hand them out too */
        PyObject *d = tuple_n(fr, RK_NF_OF(ns));
        if (!d) { Py_DECREF(a); Py_DECREF(b); Py_DECREF(c); return NULL; }
        res = PyTuple_Pack(4, a, b, c, d);
        Py_DECREF(d);
    } else {
        res = PyTuple_Pack(3, a, b, c);
    }
    Py_DECREF(a); Py_DECREF(b); Py_DECREF(c);
    return res;
}

/* locate(kind, method, frame, t, y, h, k1, g0, g1, y_new, k_new, rail_len, structure_len, watch)
 * -> (step length, state there): stepper._locate, statement for statement. */
static PyObject *Kernel_locate(Kernel *self, PyObject *args)
{
    int method, frame, ns = self->p.ns;
    double t, h, g0, g1, y[NSA], k1[NSA], yn[NSA], kn[NSA], yb[NSA], res;
    PyObject *ys, *k1s, *yns, *kns;
    RkEventSpec ev;
    if (!PyArg_ParseTuple(args, "iiidOdOddOOddd", &ev.kind, &method, &frame, &t, &ys, &h, &k1s, &g0, &g1, &yns,
                          &kns, &ev.rail_len, &ev.ls, &ev.watch))
        return NULL;
    if (method < 0 || method > 3 || !TAB[method].set || ev.kind < 0 || ev.kind > RK_G_LEAVE) {
        PyErr_SetString(PyExc_ValueError, "unknown method or event kind");
        return NULL;
    }
    if (readns(ys, y, ns) < 0 || readns(k1s, k1, ns) < 0 || readns(yns, yn, ns) < 0 || readns(kns, kn, ns) < 0)
        return NULL;
    ev.frame = frame;
    res = rk_locate(&self->p, &TAB[method], &ev, frame, t, y, h, k1, g0, g1, yn, kn, yb);
    return Py_BuildValue("(dN)", res, tuple_n(yb, ns));
}

/* run(method, frame, t, y, k1, forces, h_next, seg_end, t_limit, t_stop, knots, dt, rtol, atol, moved,
 *     past_apogee, watch, max_alt, rail_len, structure_len, segment, n_max, record)
 *     -> None | (n, (t, y, max_alt, h_next, k1, forces) of the last step)
 *
 * The plain steps of FlightStepper.step, in a loop: inside one stage segment, with constant inputs.
 * Each step is the one step() takes (the same step ends: the segment's end, t_limit, thrust knots,
 * the fixed grid or rk45's error control, in the same arithmetic; held on the pad, the position
 * kept), so the states are the ones step() returns.  The loop stops before any step that step()
 * treats specially (liftoff, rail exit, the hold's end, an apogee, landing or watched-altitude crossing inside it,
 * a heading to align, a step-size underflow, a zero rk45 step proposal) and after a step reaching
 * the segment's end or t_stop (<= t_limit): the caller takes that step with step().  dt: the fixed step
 * (euler, rk4) or rk45's largest step (<= 0: none); watch: NaN for none.  record: None or an
 * array.array('d') that gets, per step, the numbers t, y (ns: 7, or 13 with attitude), forces (8, or
 * 10 with attitude), segment, on_rail, moved, past_apogee, landed, lifted_off (simulate's trajectory
 * rows, stepper.ROW_FIELDS or ROW_FIELDS_ATTITUDE: 22 or 30 numbers). */
/* ---- Model (the struct; its methods below) and BrakeController ---- */
typedef struct {
    PyObject_HEAD
    RkRocketData *d;
    double *aw;
} ModelObj;

static PyTypeObject ModelType;

/* BrakeController: flight/airbrakes.py's sampled controller (rkbrake.c RkBrakeCtl) with its log, for
 * SampledAirbrakeController to delegate to and Kernel.run to fly between its steps. */
typedef struct {
    PyObject_HEAD
    PyObject *model;    /* the ModelObj whose air-brake table the flight flies */
    PyObject *believed; /* the ModelObj its predictor uses (what the flight computer believes) */
    RkBrakeCtl c;
    RkBrakePredictor pred;
    double *sch, *ring;
    double *log; /* (t, level) pairs */
    Py_ssize_t nlog, caplog;
    double *pr;  /* (t, h, v, level, closed) of each prediction */
    Py_ssize_t npr, cappr;
} BrakeObj;

static PyTypeObject BrakeType;

static void Brake_dealloc(BrakeObj *self)
{
    Py_XDECREF(self->model);
    Py_XDECREF(self->believed);
    PyMem_Free(self->sch);
    PyMem_Free(self->ring);
    PyMem_Free(self->log);
    PyMem_Free(self->pr);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int grow(double **a, Py_ssize_t *cap, Py_ssize_t need)
{
    Py_ssize_t nc;
    double *na;
    if (need <= *cap) return 0;
    nc = *cap ? *cap * 2 : 256;
    while (nc < need) nc *= 2;
    na = PyMem_Realloc(*a, sizeof(double) * (size_t)nc);
    if (!na) { PyErr_NoMemory(); return -1; }
    *a = na;
    *cap = nc;
    return 0;
}

/* keep a sample's record: the level log, the prediction */
static int brake_keep(BrakeObj *self, const RkBrakeSample *r)
{
    if (grow(&self->log, &self->caplog, 2 * (self->nlog + 1)) < 0) return -1;
    self->log[2 * self->nlog] = r->t;
    self->log[2 * self->nlog + 1] = r->level;
    self->nlog++;
    if (r->predicted) {
        double *q;
        if (grow(&self->pr, &self->cappr, 5 * (self->npr + 1)) < 0) return -1;
        q = self->pr + 5 * self->npr;
        q[0] = r->t; q[1] = r->h; q[2] = r->v; q[3] = r->demand; q[4] = r->closed;
        self->npr++;
    }
    return 0;
}

/* BrakeController(model, believed, kind, rate_hz, max_rate_per_s (<= 0: none), burnout_s, tol_s, deploy_after_burnout,
 *                 schedule_t, schedule_level, target_m, noise_m, delay_s, seed, layer_m, level_tol, apogee_tol_m,
 *                 max_iter) */
static int Brake_init(BrakeObj *self, PyObject *args, PyObject *kwds)
{
    PyObject *model, *believed, *st, *sl;
    int kind, deploy, max_iter, n1 = 0, n2 = 0, cap;
    double rate, max_rate, burnout, tol, target, noise, delay, layer, ltol, atol, *a = NULL, *b = NULL;
    unsigned long long seed;
    if (!PyArg_ParseTuple(args, "O!O!iddddpOOdddKdddi", &ModelType, &model, &ModelType, &believed, &kind, &rate,
                          &max_rate, &burnout, &tol, &deploy, &st, &sl, &target, &noise, &delay, &seed, &layer, &ltol,
                          &atol, &max_iter))
        return -1;
    if (!((ModelObj *)model)->d->model.has_brake || !((ModelObj *)believed)->d->model.has_brake) {
        PyErr_SetString(PyExc_ValueError, "the model block has no air brakes");
        return -1;
    }
    if (!(rate > 0.0) || !(layer > 0.0) || (kind != RK_BRAKE_SCHEDULE && kind != RK_BRAKE_APOGEE)) {
        PyErr_SetString(PyExc_ValueError, "rate > 0, layer > 0, kind 0 or 1");
        return -1;
    }
    if (read_array(st, &a, &n1) < 0 || read_array(sl, &b, &n2) < 0 || n1 != n2) {
        PyMem_Free(a); PyMem_Free(b);
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "schedule times and levels differ in length");
        return -1;
    }
    PyMem_Free(self->sch);
    self->sch = PyMem_Malloc(sizeof(double) * (size_t)(2 * n1 + 2));
    if (!self->sch) { PyMem_Free(a); PyMem_Free(b); PyErr_NoMemory(); return -1; }
    if (n1) { memcpy(self->sch, a, sizeof(double) * (size_t)n1); memcpy(self->sch + n1, b, sizeof(double) * (size_t)n1); }
    PyMem_Free(a); PyMem_Free(b);
    cap = rk_brake_ring_size(delay, rate);
    PyMem_Free(self->ring);
    self->ring = PyMem_Malloc(sizeof(double) * 3 * (size_t)cap);
    if (!self->ring) { PyErr_NoMemory(); return -1; }
    Py_INCREF(model);
    Py_XSETREF(self->model, model);
    Py_INCREF(believed);
    Py_XSETREF(self->believed, believed);
    rk_brake_predictor_setup(&self->pred, &((ModelObj *)believed)->d->model, layer);
    memset(&self->c, 0, sizeof self->c);
    self->c.kind = kind; self->c.deploy_after_burnout = deploy; self->c.nsch = n1;
    self->c.rate = rate; self->c.period = 1.0 / rate;
    self->c.step = max_rate > 0.0 ? max_rate * self->c.period : INFINITY;
    self->c.burnout = burnout; self->c.tol = tol;
    self->c.sch_t = self->sch; self->c.sch_l = self->sch + n1;
    self->c.target = target; self->c.noise = noise; self->c.delay = delay;
    self->c.pred = &self->pred; self->c.level_tol = ltol; self->c.apogee_tol = atol; self->c.max_iter = max_iter;
    self->c.rng = seed;
    self->c.rt = self->ring; self->c.rh = self->ring + cap; self->c.rv = self->ring + 2 * cap;
    self->c.cap = cap; self->c.n = 0; self->c.head = cap - 1;
    self->nlog = self->npr = 0;
    return 0;
}

/* SampledAirbrakeController.sample: the apogee rule, then every due instant */
static int brake_sample(BrakeObj *self, double t, double h, double v, int apogee)
{
    RkBrakeSample r;
    if (rk_brake_apogee(&self->c, t, v, apogee, &r)) return brake_keep(self, &r);
    while (rk_brake_due(&self->c, t)) {
        rk_brake_instant_sample(&self->c, t, h, v, &r);
        if (brake_keep(self, &r) < 0) return -1;
    }
    return 0;
}

/* sample(t, altitude_m, vertical_velocity_m_s, apogee_event) -> the level from now on */
static PyObject *Brake_sample(BrakeObj *self, PyObject *args)
{
    double t, h, v;
    int apogee;
    if (!PyArg_ParseTuple(args, "dddp", &t, &h, &v, &apogee)) return NULL;
    if (brake_sample(self, t, h, v, apogee) < 0) return NULL;
    return PyFloat_FromDouble(self->c.level);
}

/* next_time() -> the next sampling instant s, or None once retracted */
static PyObject *Brake_next_time(BrakeObj *self, PyObject *unused)
{
    if (self->c.retracted) Py_RETURN_NONE;
    return PyFloat_FromDouble(rk_brake_instant(&self->c, self->c.k));
}

/* state() -> (level, retracted, k, reach: None or (fully open m, closed m, t s)) */
static PyObject *Brake_state(BrakeObj *self, PyObject *unused)
{
    PyObject *reach;
    if (self->c.reach_set) reach = Py_BuildValue("(ddd)", self->c.reach_lo, self->c.reach_hi, self->c.reach_t);
    else { reach = Py_None; Py_INCREF(reach); }
    if (!reach) return NULL;
    return Py_BuildValue("(diLN)", self->c.level, self->c.retracted, self->c.k, reach);
}

/* log() -> bytes of (t, level) pairs; predictions() -> bytes of (t, h, v, level, closed) rows */
static PyObject *Brake_log(BrakeObj *self, PyObject *unused)
{
    return PyBytes_FromStringAndSize((const char *)self->log, (Py_ssize_t)sizeof(double) * 2 * self->nlog);
}

static PyObject *Brake_predictions(BrakeObj *self, PyObject *unused)
{
    return PyBytes_FromStringAndSize((const char *)self->pr, (Py_ssize_t)sizeof(double) * 5 * self->npr);
}

static PyMethodDef Brake_methods[] = {
    {"sample", (PyCFunction)Brake_sample, METH_VARARGS, "sample(t, h, v, apogee) -> level"},
    {"next_time", (PyCFunction)Brake_next_time, METH_NOARGS, "the next sampling instant, or None"},
    {"state", (PyCFunction)Brake_state, METH_NOARGS, "(level, retracted, k, reach)"},
    {"log", (PyCFunction)Brake_log, METH_NOARGS, "bytes of (t, level) doubles"},
    {"predictions", (PyCFunction)Brake_predictions, METH_NOARGS, "bytes of (t, h, v, level, closed) doubles"},
    {NULL}
};

static PyTypeObject BrakeType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rocketfmu.core._kernel.BrakeController",
    .tp_basicsize = sizeof(BrakeObj),
    .tp_dealloc = (destructor)Brake_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Brake_init,
    .tp_methods = Brake_methods,
    .tp_doc = "The air-brake controller flown between the kernel's steps (rkbrake.c)",
};

/* The params p with the air brakes at level (core.model.AirbrakeDrag.params: closed at <= 0) */
static void brake_params(RkParams *p, const RkModel *m, double level)
{
    if (level > 0.0) {
        p->has_brake = 1;
        p->nbl = m->brake_nl; p->nbm = m->brake_nm; p->brake_override = m->brake_override;
        p->bl = m->brake_levels; p->bm = m->brake_mach; p->bc = m->brake_cd;
        p->brake_area = m->brake_area; p->brake_level = level;
    } else {
        p->has_brake = 0;
        p->nbl = p->nbm = p->brake_override = 0;
        p->bl = p->bm = p->bc = NULL;
        p->brake_area = p->brake_level = 0.0;
    }
}

static PyObject *Kernel_run(Kernel *self, PyObject *args)
{
    int method, frame, moved, past, n_max, nk = 0, count, seg_i, j, ns = self->p.ns, nf = RK_NF_OF(ns);
    int row = RK_ROW_LEN(ns);
    double t, y[NSA], k1[NSA], fr[RK_NF], h_next, seg_end, t_limit, t_stop, dt, rtol, atol, watch, max_alt, rail_len, ls;
    double *knots = NULL, *rows = NULL;
    PyObject *ys, *k1s, *frs, *ks, *rec, *last, *brakes = Py_None;
    RkRunArgs A;
    RkRunState S;
    if (!PyArg_ParseTuple(args, "iidOOOddddOdddppddddiiO|O", &method, &frame, &t, &ys, &k1s, &frs, &h_next, &seg_end,
                          &t_limit, &t_stop, &ks, &dt, &rtol, &atol, &moved, &past, &watch, &max_alt, &rail_len,
                          &ls, &seg_i, &n_max, &rec, &brakes))
        return NULL;
    if (brakes != Py_None && !PyObject_TypeCheck(brakes, &BrakeType)) {
        PyErr_SetString(PyExc_TypeError, "brakes must be a BrakeController or None");
        return NULL;
    }
    if (method < 0 || method > 3 || !TAB[method].set) {
        PyErr_SetString(PyExc_ValueError, "unknown method");
        return NULL;
    }
    if (!(TAB[method].has_e && TAB[method].fsal) && !(dt > 0.0)) {
        PyErr_SetString(PyExc_ValueError, "a fixed-step method needs dt > 0");
        return NULL;
    }
    if (readns(ys, y, ns) < 0 || readns(k1s, k1, ns) < 0) return NULL;
    {
        PyObject *fast = PySequence_Fast(frs, "forces must be a sequence of floats");
        if (!fast) return NULL;
        if (PySequence_Fast_GET_SIZE(fast) != nf) {
            Py_DECREF(fast);
            PyErr_Format(PyExc_ValueError, "forces must have %d components", nf);
            return NULL;
        }
        for (j = 0; j < nf; j++) fr[j] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(fast, j));
        Py_DECREF(fast);
        if (PyErr_Occurred()) return NULL;
    }
    if (n_max < 1) n_max = 1;
    if (read_array(ks, &knots, &nk) < 0) { PyMem_Free(knots); return NULL; }
    if (rec != Py_None) {
        if (n_max > 4096) n_max = 4096; /* one buffer of rows per call */
        if (!(rows = PyMem_Malloc(sizeof(double) * row * (size_t)n_max))) {
            PyMem_Free(knots);
            return PyErr_NoMemory();
        }
    }
    A.method = method; A.frame = frame; A.moved = moved; A.past = past; A.seg_i = seg_i; A.n_max = n_max;
    A.nk = nk; A.knots = knots; A.seg_end = seg_end; A.t_limit = t_limit; A.t_stop = t_stop; A.dt = dt;
    A.rtol = rtol; A.atol = atol; A.watch = watch; A.rail_len = rail_len; A.ls = ls; A.rows = rows;
    A.stats = NULL;
    S.t = t; S.max_alt = max_alt; S.h_next = h_next;
    S.hint = 0; /* the Python stepper's step() tries afresh */
    for (j = 0; j < ns; j++) { S.y[j] = y[j]; S.k1[j] = k1[j]; }
    for (j = 0; j < nf; j++) S.fr[j] = fr[j];
    if (brakes == Py_None) count = rk_run(&self->p, &A, &S);
    else {
        /* simulate()'s loop with an event-driven air-brake controller, here: each run ends on the
         * controller's next instant when that comes first (at the instant less its tolerance),
         * the controller samples there from the state (altitude y[3], vertical velocity k1[3]),
         * and a new level gives new rates at the state (step() with new inputs) */
        BrakeObj *b = (BrakeObj *)brakes;
        const RkModel *bm = &((ModelObj *)b->model)->d->model;
        RkParams P = self->p;
        int c;
        count = 0;
        for (;;) {
            double tn = rk_brake_instant(&b->c, b->c.k), old = b->c.level;
            int at_instant = !b->c.retracted && tn > S.t && tn < t_limit;
            A.t_limit = at_instant ? tn : t_limit;
            A.t_stop = at_instant ? tn - b->c.tol : t_stop;
            A.n_max = n_max - count;
            A.rows = rows ? rows + row * (size_t)count : NULL;
            c = rk_run(&P, &A, &S);
            count += c;
            if (!c || !at_instant || count >= n_max || !rk_brake_due(&b->c, S.t)) break;
            if (brake_sample(b, S.t, S.y[3], S.k1[3], 0) < 0) { PyMem_Free(knots); PyMem_Free(rows); return NULL; }
            if (b->c.level != old) {
                brake_params(&P, bm, b->c.level);
                rk_deriv(&P, frame, S.t, S.y, S.k1, S.fr);
            }
        }
    }
    PyMem_Free(knots);
    if (rows) {
        if (count) {
            PyObject *b = PyBytes_FromStringAndSize((const char *)rows, sizeof(double) * row * (Py_ssize_t)count);
            PyObject *r = b ? PyObject_CallMethod(rec, "frombytes", "O", b) : NULL;
            Py_XDECREF(b);
            if (!r) { PyMem_Free(rows); return NULL; }
            Py_DECREF(r);
        }
        PyMem_Free(rows);
    }
    if (!count) Py_RETURN_NONE;
    last = Py_BuildValue("(dNddNN)", S.t, tuple_n(S.y, ns), S.max_alt, S.h_next, tuple_n(S.k1, ns),
                         tuple_n(S.fr, nf));
    if (!last) return NULL;
    return Py_BuildValue("(iN)", count, last);
}

static PyMethodDef Kernel_methods[] = {
    {"deriv", (PyCFunction)Kernel_deriv, METH_VARARGS, "deriv(frame, t, y) -> (dy, forces)"},
    {"step", (PyCFunction)Kernel_step, METH_VARARGS, "step(method, frame, t, y, h, k1) -> (y_new, k_last, err)"},
    {"run", (PyCFunction)Kernel_run, METH_VARARGS, "run(...) -> the plain steps of FlightStepper.step in a loop"},
    {"locate", (PyCFunction)Kernel_locate, METH_VARARGS, "locate(...) -> (step length, state): stepper._locate"},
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


/* ---- Model: a whole flight model (core/blob.py's block) flown without a trajectory (ModelObj above) ---- */

static void Model_dealloc(ModelObj *self)
{
    rk_data_free(self->d);
    PyMem_Free(self->aw);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* Model(blob): blob is core.blob.encode(model, ...) */
static int Model_init(ModelObj *self, PyObject *args, PyObject *kwds)
{
    Py_buffer buf;
    char err[512];
    int n;
    if (!PyArg_ParseTuple(args, "y*", &buf)) return -1;
    rk_data_free(self->d);
    self->d = rk_data_parse(buf.buf, (size_t)buf.len, "the model block", err, sizeof err);
    PyBuffer_Release(&buf);
    if (!self->d) { PyErr_SetString(PyExc_ValueError, err); return -1; }
    n = self->d->model.has_air ? self->d->model.air.n : 1;
    PyMem_Free(self->aw);
    self->aw = PyMem_Malloc(sizeof(double) * 2 * (size_t)n);
    if (!self->aw) { PyErr_NoMemory(); return -1; }
    return 0;
}

static PyObject *event_tuple(const RkEvent *e)
{
    return Py_BuildValue("(iidddddddddd)", e->kind, e->stage, e->t, e->x, e->h, e->vx, e->vy, e->m, e->c, e->vc,
                         e->east, e->north);
}

/* simulate(frame, method, dt, rtol, atol, launch_angle_rad, heading_rad, rail_length_m, cd_scale,
 *          thrust_scale, recovery, wind_speed, wind_east, wind_north, t_max[, wind_along, wind_east, wind_north])
 * (the optional three: the flight's constant wind, m/s, instead of the model's)
 *   -> (events, (max_speed, max_mach, max_q, max_alt, acc_before, acc_after, rows_after, rows), (landed, lifted_off))
 * flight.simulate.simulate without its trajectory (rkflight.c rk_simulate); recovery: None or the
 * five RecoverySettings numbers; events: (kind, stage, t, x, h, vx, vy, m, c, vc, east, north). */
static PyObject *Model_simulate(ModelObj *self, PyObject *args)
{
    int frame, method, i, rc;
    double dt, rtol, atol, angle, heading, rail, cds, ths, t_max, par[RK_N_RECOVERY], wa = NAN, we = NAN, wn = NAN;
    PyObject *rec, *events, *res;
    RkInputs wind;
    RkFlight f;
    RkSimResult *r;
    if (!PyArg_ParseTuple(args, "iiddddddddOdddd|ddd", &frame, &method, &dt, &rtol, &atol, &angle, &heading, &rail,
                          &cds, &ths, &rec, &wind.wind, &wind.east, &wind.north, &t_max, &wa, &we, &wn))
        return NULL;
    if (frame < 0 || frame > 1 || method < 0 || method > 2) {
        PyErr_SetString(PyExc_ValueError, "frame 0..1, method 0..2");
        return NULL;
    }
    if (rec != Py_None && !PyArg_ParseTuple(rec, "ddddd", &par[0], &par[1], &par[2], &par[3], &par[4])) return NULL;
    wind.cda = 0.0;
    wind.brake = 0.0; /* the whole-flight model flies its air brakes closed */
    f.awx = self->aw;
    f.awc = self->aw + (self->d->model.has_air ? self->d->model.air.n : 1);
    rk_flight_setup(&f, &self->d->model, frame, method, dt, rtol, atol, angle, heading, rail, cds, ths);
    if (!isnan(wa)) { f.wind_along = wa; f.wind_east = we; f.wind_north = wn; }
    r = PyMem_Malloc(sizeof *r);
    if (!r) return PyErr_NoMemory();
    Py_BEGIN_ALLOW_THREADS
    rc = rk_simulate(&f, rec == Py_None ? NULL : par, &wind, t_max, r);
    Py_END_ALLOW_THREADS
    if (rc < 0) {
        /* the Python stepper's text (PyErr_Format has no %g): t as its repr */
        char *ts = PyOS_double_to_string(r->last.t, 'r', 0, 0, NULL);
        if (ts) {
            PyErr_Format(PyExc_ArithmeticError, "rk45 step size underflow at t = %s s", ts);
            PyMem_Free(ts);
        }
        PyMem_Free(r);
        return NULL;
    }
    if (r->n_events > RK_SIM_MAX_EVENTS) {
        PyErr_Format(PyExc_RuntimeError, "%d events: more than the %d a summary flight keeps", r->n_events,
                     RK_SIM_MAX_EVENTS);
        PyMem_Free(r);
        return NULL;
    }
    events = PyTuple_New(r->n_events);
    if (!events) { PyMem_Free(r); return NULL; }
    for (i = 0; i < r->n_events; i++) {
        PyObject *e = event_tuple(&r->events[i]);
        if (!e) { Py_DECREF(events); PyMem_Free(r); return NULL; }
        PyTuple_SET_ITEM(events, i, e);
    }
    res = Py_BuildValue("(N(ddddddllddd)(ii))", events, r->stats.max_speed, r->stats.max_mach, r->stats.max_q,
                        r->stats.max_alt, r->stats.acc_before, r->stats.acc_after, r->stats.n_after, r->stats.n_rows,
                        r->stats.max_aoa, r->stats.aoa_t, r->stats.aoa_h, r->last.landed, r->last.lifted_off);
    PyMem_Free(r);
    return res;
}

/* The study outputs of a trajectory-free flight (analysis/studies.py OUTPUTS, by flight.simulate
 * _summary_of's rules: the first apogee and landing events, else the largest altitude and NaN) and
 * its status: 0, 1 an rk45 step-size underflow, 2 more events than a summary flight keeps. */
#define RK_BATCH_OUT 12
static void batch_outputs(const RkSimResult *r, int rc, double *o)
{
    const RkEvent *apo = NULL, *land = NULL;
    int i;
    for (i = 0; i < RK_BATCH_OUT; i++) o[i] = NAN;
    if (rc < 0 || r->n_events > RK_SIM_MAX_EVENTS) { o[11] = rc < 0 ? 1.0 : 2.0; return; }
    for (i = 0; i < r->n_events; i++) {
        const RkEvent *e = &r->events[i];
        if (e->kind == RK_EV_APOGEE && !apo) apo = e;
        if (e->kind == RK_EV_LANDING && !land) land = e;
    }
    o[0] = apo ? apo->h : r->stats.max_alt;
    if (apo) { o[1] = apo->t; o[9] = apo->east; o[10] = apo->north; }
    if (land) { o[2] = land->x; o[3] = land->t; o[7] = land->east; o[8] = land->north; }
    o[4] = r->stats.max_speed; o[5] = r->stats.max_mach; o[6] = r->stats.acc_before;
    o[11] = 0.0;
}

/* simulate_batch(frame, method, dt, rtol, atol, recovery, t_max, launches) -> bytes
 * Many flights of one model in one call, each simulate(...)'s with its own launch values and no
 * extra wind: launches a buffer of n x 8 doubles (launch_angle_rad, heading_rad, rail_length_m,
 * cd_scale, thrust_scale, and the constant wind along, east, north m/s: flight.simulate.Launch);
 * returns n x 12 doubles: apogee_m, apogee_time_s, landing_distance_m, landing_time_s,
 * max_speed_m_s, max_mach, max_acceleration_m_s2, landing_east_m, landing_north_m, apogee_east_m,
 * apogee_north_m, status (batch_outputs).  The GIL is released for the whole batch. */
static PyObject *Model_simulate_batch(ModelObj *self, PyObject *args)
{
    int frame, method, rc = 0;
    double dt, rtol, atol, t_max, par[RK_N_RECOVERY];
    PyObject *rec, *out;
    Py_buffer buf;
    Py_ssize_t n, i;
    RkInputs wind;
    RkFlight f;
    RkSimResult *r;
    double *res;
    const double *L;
    if (!PyArg_ParseTuple(args, "iidddOdy*", &frame, &method, &dt, &rtol, &atol, &rec, &t_max, &buf)) return NULL;
    if (frame < 0 || frame > 1 || method < 0 || method > 2 || buf.len % (Py_ssize_t)(8 * sizeof(double))) {
        PyBuffer_Release(&buf);
        PyErr_SetString(PyExc_ValueError, "frame 0..1, method 0..2, launches n x 8 doubles");
        return NULL;
    }
    if (rec != Py_None && !PyArg_ParseTuple(rec, "ddddd", &par[0], &par[1], &par[2], &par[3], &par[4])) {
        PyBuffer_Release(&buf);
        return NULL;
    }
    n = buf.len / (Py_ssize_t)(8 * sizeof(double));
    out = PyBytes_FromStringAndSize(NULL, n * RK_BATCH_OUT * (Py_ssize_t)sizeof(double));
    r = PyMem_Malloc(sizeof *r);
    if (!out || !r) { Py_XDECREF(out); PyMem_Free(r); PyBuffer_Release(&buf); return PyErr_NoMemory(); }
    res = (double *)PyBytes_AS_STRING(out);
    L = (const double *)buf.buf;
    memset(&wind, 0, sizeof wind); /* no extra wind, no drag area, the air brakes closed */
    f.awx = self->aw;
    f.awc = self->aw + (self->d->model.has_air ? self->d->model.air.n : 1);
    Py_BEGIN_ALLOW_THREADS
    for (i = 0; i < n; i++) {
        const double *l = L + 8 * i;
        rk_flight_setup(&f, &self->d->model, frame, method, dt, rtol, atol, l[0], l[1], l[2], l[3], l[4]);
        f.wind_along = l[5]; f.wind_east = l[6]; f.wind_north = l[7];
        rc = rk_simulate(&f, rec == Py_None ? NULL : par, &wind, t_max, r);
        batch_outputs(r, rc, res + RK_BATCH_OUT * i);
    }
    Py_END_ALLOW_THREADS
    PyMem_Free(r);
    PyBuffer_Release(&buf);
    return out;
}

/* brake_predict(layer_m, h, v, level) -> apogee m AGL (flight.airbrakes ApogeeController.predict_apogee_m);
 * brake_level_for(layer_m, h, v, target, guess, level_tol, apogee_tol, max_iter) -> (level, apogee closed m,
 * predictions)
 * (ApogeeController.level_for).  The model must have air brakes. */
static int brake_predictor(ModelObj *self, double layer_m, RkBrakePredictor *p)
{
    if (!self->d->model.has_brake) {
        PyErr_SetString(PyExc_ValueError, "the model block has no air brakes");
        return -1;
    }
    if (!(layer_m > 0.0)) {
        PyErr_SetString(PyExc_ValueError, "layer_m must be > 0");
        return -1;
    }
    rk_brake_predictor_setup(p, &self->d->model, layer_m);
    return 0;
}

static PyObject *Model_brake_predict(ModelObj *self, PyObject *args)
{
    double layer, h, v, level;
    RkBrakePredictor p;
    if (!PyArg_ParseTuple(args, "dddd", &layer, &h, &v, &level)) return NULL;
    if (brake_predictor(self, layer, &p) < 0) return NULL;
    return PyFloat_FromDouble(rk_brake_predict(&p, h, v, level));
}

static PyObject *Model_brake_level_for(ModelObj *self, PyObject *args)
{
    double layer, h, v, target, guess, tol, atol, closed, level;
    int max_iter, n;
    RkBrakePredictor p;
    if (!PyArg_ParseTuple(args, "dddddddi", &layer, &h, &v, &target, &guess, &tol, &atol, &max_iter)) return NULL;
    if (brake_predictor(self, layer, &p) < 0) return NULL;
    level = rk_brake_level_for(&p, h, v, target, guess, tol, atol, max_iter, &closed, &n);
    return Py_BuildValue("(ddi)", level, closed, n);
}

static PyMethodDef Model_methods[] = {
    {"simulate", (PyCFunction)Model_simulate, METH_VARARGS, "the flight's events and maxima, no trajectory"},
    {"simulate_batch", (PyCFunction)Model_simulate_batch, METH_VARARGS,
     "many flights' study outputs, each with its own launch values"},
    {"brake_predict", (PyCFunction)Model_brake_predict, METH_VARARGS, "the air-brake controller's predicted apogee"},
    {"brake_level_for", (PyCFunction)Model_brake_level_for, METH_VARARGS,
     "the air-brake controller's level for a target apogee"},
    {NULL}
};

static PyTypeObject ModelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rocketfmu.core._kernel.Model",
    .tp_basicsize = sizeof(ModelObj),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Model_init,
    .tp_dealloc = (destructor)Model_dealloc,
    .tp_methods = Model_methods,
    .tp_doc = "A whole flight model (core.blob), flown by the C stepper without a trajectory",
};

/* configure(G0, RE, R0, T0, INV_T0, P0_RHO, A_K, TROPO_EXP, G_OVER_R, RHO_K, V_HOLD, layers) */
static PyObject *configure(PyObject *mod, PyObject *args)
{
    PyObject *layers, *fast;
    Py_ssize_t i, n;
    if (!PyArg_ParseTuple(args, "dddddddddddO", &CONST.G0, &CONST.RE, &CONST.R0, &CONST.T0, &CONST.INV_T0,
                          &CONST.P0_RHO, &CONST.A_K, &CONST.TROPO_EXP, &CONST.G_OVER_R, &CONST.RHO_K, &CONST.V_HOLD,
                          &layers))
        return NULL;
    fast = PySequence_Fast(layers, "layers must be a sequence");
    if (!fast) return NULL;
    n = PySequence_Fast_GET_SIZE(fast);
    if (n < 1 || n > 16) { Py_DECREF(fast); PyErr_SetString(PyExc_ValueError, "1 to 16 layers"); return NULL; }
    for (i = 0; i < n; i++) {
        PyObject *row = PySequence_Fast_GET_ITEM(fast, i);
        if (!PyArg_ParseTuple(row, "ddddd", &CONST.lhb[i], &CONST.llb[i], &CONST.ltb[i], &CONST.lpb[i],
                              &CONST.lexpo[i])) {
            Py_DECREF(fast);
            return NULL;
        }
    }
    CONST.nlayers = (int)n;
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
    memset(&TAB[id], 0, sizeof(RkTableau));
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
    rk_tableau_prepare(&TAB[id]);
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
    if (PyType_Ready(&KernelType) < 0 || PyType_Ready(&ModelType) < 0 || PyType_Ready(&BrakeType) < 0) return NULL;
    m = PyModule_Create(&moduledef);
    if (!m) return NULL;
    Py_INCREF(&KernelType);
    if (PyModule_AddObject(m, "Kernel", (PyObject *)&KernelType) < 0) {
        Py_DECREF(&KernelType);
        Py_DECREF(m);
        return NULL;
    }
    Py_INCREF(&ModelType);
    if (PyModule_AddObject(m, "Model", (PyObject *)&ModelType) < 0) {
        Py_DECREF(&ModelType);
        Py_DECREF(m);
        return NULL;
    }
    Py_INCREF(&BrakeType);
    if (PyModule_AddObject(m, "BrakeController", (PyObject *)&BrakeType) < 0) {
        Py_DECREF(&BrakeType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
