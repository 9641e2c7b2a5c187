/* The flight model's physics in plain C99: see rkcore.h. */
#include <math.h>
#include <string.h>
#include "rkcore.h"

void rk_atmosphere(const RkConst *K, double z, double *rho, double *a)
{
    double h = K->R0 * z / (K->R0 + z), t, p;
    int i;
    if (0.0 <= h && h < 11000.0) {
        t = K->T0 - 0.0065 * h;
        *rho = K->P0_RHO * pow(t * K->INV_T0, K->TROPO_EXP) / t;
        *a = sqrt(K->A_K * t);
        return;
    }
    i = K->nlayers - 1;
    while (i > 0 && h < K->lhb[i]) i--;
    if (K->llb[i] == 0.0) {
        t = K->ltb[i];
        p = K->lpb[i] * exp(-K->G_OVER_R * (h - K->lhb[i]) / t);
    } else {
        t = K->ltb[i] + K->llb[i] * (h - K->lhb[i]);
        p = K->lpb[i] * pow(K->ltb[i] / t, K->lexpo[i]);
    }
    *rho = p * K->RHO_K / t;
    *a = sqrt(K->A_K * t);
}


/* core/atmosphere.py temperature_pressure: eqs. 23 and 33a/33b of the 1976 standard */
void rk_temperature_pressure(const RkConst *K, double z, double *t, double *p)
{
    double h = K->R0 * z / (K->R0 + z);
    int i = K->nlayers - 1;
    while (i > 0 && h < K->lhb[i]) i--;
    if (K->llb[i] == 0.0) {
        *t = K->ltb[i];
        *p = K->lpb[i] * exp(-K->G_OVER_R * (h - K->lhb[i]) / K->ltb[i]);
        return;
    }
    *t = K->ltb[i] + K->llb[i] * (h - K->lhb[i]);
    *p = K->lpb[i] * pow(K->ltb[i] / *t, K->lexpo[i]);
}

int rk_bisect_right(const double *xs, int n, double x)
{
    int lo = 0, hi = n;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (x < xs[mid]) hi = mid; else lo = mid + 1;
    }
    return lo;
}

/* Cd of a 2-D table at a Mach number and an altitude h (m AGL): core/model.py _cd_rows */
static double cd_rows(const RkParams *k, double mach, double h)
{
    int nm = k->nd, j, r, o;
    double fm, fz, lo, hi;
    if (mach <= k->dm[0]) { j = 0; fm = 0.0; }
    else if (mach >= k->dm[nm - 1]) { j = nm - 1; fm = 0.0; }
    else { j = (int)rk_bisect_right(k->dm, nm, mach) - 1; fm = (mach - k->dm[j]) / (k->dm[j + 1] - k->dm[j]); }
    if (h <= k->dz[0]) { r = 0; fz = 0.0; }
    else if (h >= k->dz[k->nz - 1]) { r = k->nz - 1; fz = 0.0; }
    else { r = (int)rk_bisect_right(k->dz, k->nz, h) - 1; fz = (h - k->dz[r]) / (k->dz[r + 1] - k->dz[r]); }
    o = r * nm + j;
    lo = fm != 0.0 ? k->dc[o] + (k->dc[o + 1] - k->dc[o]) * fm : k->dc[o];
    if (fz == 0.0) return lo;
    o += nm;
    hi = fm != 0.0 ? k->dc[o] + (k->dc[o + 1] - k->dc[o]) * fm : k->dc[o];
    return lo + (hi - lo) * fz;
}

/* forces(): out = ax, ay, mdot, thrust, cd, mach, q, ac (core/model.py forces) */
void rk_forces(const RkParams *k, double t, double m, double vx, double vy, double vc, double h, double *out)
{
    const RkConst *K = k->k;
    double thrust, mdot, f, z, g, r, vax, vac, va, mach, cd, q, kk, rho, a, fi = 0.0;
    int ai = 0;
    if (k->nm) {
        double tau = t - k->t_ig;
        const double *mt = k->mt, *mf = k->mf;
        if (tau < mt[0] || tau > mt[k->nm - 1]) {
            f = 0.0;
        } else if (k->nm == 2) {
            f = mf[0] + (mf[1] - mf[0]) * (tau - mt[0]) / (mt[1] - mt[0]);
        } else {
            int i = rk_bisect_right(mt, k->nm, tau);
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
        g = K->G0;
    } else {
        r = K->RE / (K->RE + z);
        g = K->G0 * r * r;
    }
    if (!k->na) {
        vax = vx - k->wind;
        vac = vc - k->windc;
    } else {
        double sidx = (z - k->az0) * k->ainv;
        if (sidx >= k->alast) ai = -1;
        else if (sidx > 0.0) { ai = (int)sidx; fi = sidx - (double)ai; }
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
        if (!k->na) rk_atmosphere(K, z, &rho, &a);
        else if (ai >= 0) {
            double r0 = k->arho[ai], a0 = k->aa[ai];
            rho = r0 + (k->arho[ai + 1] - r0) * fi;
            a = a0 + (k->aa[ai + 1] - a0) * fi;
        } else {
            rk_atmosphere(K, z, &rho, &a);
            rho *= k->aratio;
        }
        mach = va / a;
        if (k->nz > 0) cd = cd_rows(k, mach, h);
        else if (mach <= k->dm[0]) cd = k->dc[0];
        else if (mach >= k->dm[k->nd - 1]) cd = k->dc[k->nd - 1];
        else {
            int i = rk_bisect_right(k->dm, k->nd, mach);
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
void rk_deriv(const RkParams *k, int frame, double t, const double *y, double *dy, double *fr)
{
    const RkConst *K = k->k;
    if (frame == 0) {
        rk_forces(k, t, y[4], y[0], y[1], y[5], y[3], fr);
        dy[0] = fr[0]; dy[1] = fr[1]; dy[2] = y[0]; dy[3] = y[1]; dy[4] = -fr[2]; dy[5] = fr[7]; dy[6] = y[5];
    } else {
        double speed = y[0], c = cos(y[1]), s = sin(y[1]), cp = cos(y[5]), sp = sin(y[5]);
        double vh = speed * c, vx = vh * cp, vc = vh * sp, vy = speed * s, ax, ay, ac, ah;
        rk_forces(k, t, y[4], vx, vy, vc, y[3], fr);
        ax = fr[0]; ay = fr[1]; ac = fr[7];
        ah = ax * cp + ac * sp;
        dy[0] = ah * c + ay * s;
        if (k->on_rail) {
            dy[1] = 0.0; dy[5] = 0.0;
        } else {
            dy[1] = (-K->V_HOLD < speed && speed < K->V_HOLD) ? 0.0 : (ay * c - ah * s) / speed;
            dy[5] = (-K->V_HOLD < vh && vh < K->V_HOLD) ? 0.0 : (ac * cp - ax * sp) / vh;
        }
        dy[2] = vx; dy[3] = vy; dy[4] = -fr[2]; dy[6] = vc;
    }
}


/* One Runge-Kutta step of tableau tb from (t, y) with k[0] = k1 filled in: yn, the stages in k
 * (k[s] the derivative at yn for FSAL methods, with its forces in fr) and, for embedded methods,
 * err (the error estimate, NS components).  core/integrators.py step(), statement for statement. */
void rk_tableau_prepare(RkTableau *tb)
{
    int i, l, ns = tb->s + (tb->fsal ? 1 : 0);
    for (i = 0; i < tb->s; i++) {
        tb->na[i] = 0;
        for (l = 0; l < i; l++) if (tb->a[i][l] != 0.0) tb->ai[i][tb->na[i]++] = l;
    }
    tb->nb = 0;
    for (l = 0; l < tb->s; l++) if (tb->b[l] != 0.0) tb->bi[tb->nb++] = l;
    tb->ne = 0;
    if (tb->has_e) for (l = 0; l < ns; l++) if (tb->e[l] != 0.0) tb->ei[tb->ne++] = l;
}

void rk_step(const RkParams *self, const RkTableau *tb, int frame, double t, const double *y, double h,
                    double k[RK_MAXS + 1][RK_NS], double *yn, double *fr, double *err)
{
    double yi[RK_NS], acc[RK_NS];
    int i, j, q;
    /* core/integrators.py's compiled step skips zero coefficients: sums over the nonzero ones, each
     * component's terms in the full sum's order (the loop over components inside vectorizes) */
    for (i = 1; i < tb->s; i++) {
        const int n = tb->na[i], *ix = tb->ai[i];
        const double *ar = tb->a[i];
        if (!n) {
            for (j = 0; j < RK_NS; j++) yi[j] = y[j];
        } else {
            for (j = 0; j < RK_NS; j++) acc[j] = 0.0;
            for (q = 0; q < n; q++) {
                const double a = ar[ix[q]], *kl = k[ix[q]];
                for (j = 0; j < RK_NS; j++) acc[j] += a * kl[j];
            }
            for (j = 0; j < RK_NS; j++) yi[j] = y[j] + h * acc[j];
        }
        rk_deriv(self, frame, t + tb->c[i] * h, yi, k[i], fr);
    }
    for (j = 0; j < RK_NS; j++) acc[j] = 0.0;
    for (q = 0; q < tb->nb; q++) {
        const double b = tb->b[tb->bi[q]], *kl = k[tb->bi[q]];
        for (j = 0; j < RK_NS; j++) acc[j] += b * kl[j];
    }
    for (j = 0; j < RK_NS; j++) yn[j] = y[j] + h * acc[j];
    if (tb->fsal) rk_deriv(self, frame, t + h, yn, k[tb->s], fr);
    if (tb->has_e) {
        for (j = 0; j < RK_NS; j++) acc[j] = 0.0;
        for (q = 0; q < tb->ne; q++) {
            const double e = tb->e[tb->ei[q]], *kl = k[tb->ei[q]];
            for (j = 0; j < RK_NS; j++) acc[j] += e * kl[j];
        }
        for (j = 0; j < RK_NS; j++) err[j] = h * acc[j];
    }
}

/* stepper._error_norm: sqrt(mean((err / (atol + rtol max(|y|, |y_new|)))^2)) over the 5 planar
 * quantities, each cross-range component joined to its partner as a vector. */
double rk_error_norm(int frame, const double *y, const double *yn, const double *err, double rtol, double atol)
{
    double norm = 0.0, e5[5], a5[5], b5[5];
    int j, jp = frame == 0 ? 0 : 1;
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
    return sqrt(norm / 5.0);
}


/* ---- state events (core/stepper.py _g_liftoff, _g_rail, _vy, _altitude, g_watch, _g_leave) ---- */

/* core/model.py motor_thrust (_interp_zero, then the thrust scale), N */
double rk_motor_thrust(const RkParams *k, double t)
{
    double tau = t - k->t_ig, x0, y0;
    int i;
    if (!k->nm || tau < k->mt[0] || tau > k->mt[k->nm - 1]) return 0.0;
    i = rk_bisect_right(k->mt, k->nm, tau);
    if (i >= k->nm) return k->mf[k->nm - 1] * k->thrust_scale;
    x0 = k->mt[i - 1];
    y0 = k->mf[i - 1];
    return (y0 + (k->mf[i] - y0) * (tau - x0) / (k->mt[i] - x0)) * k->thrust_scale;
}


double rk_g_event(const RkParams *k, const RkEventSpec *ev, double t, const double *y)
{
    const RkConst *K = k->k;
    switch (ev->kind) {
    case RK_G_LIFTOFF:
        return rk_motor_thrust(k, t) / y[4] - K->G0 * k->s0;
    case RK_G_RAIL: {
        double vx, vy, travelled, v, along, speed_ok;
        if (ev->frame == 0) { vx = y[0]; vy = y[1]; }
        else { double vh = y[0] * cos(y[1]); vx = vh * cos(y[5]); vy = y[0] * sin(y[1]); }
        travelled = y[2] * k->c0 + y[3] * k->s0;
        v = 2.0 * rk_motor_thrust(k, t) / y[4] * ev->ls;
        along = travelled - ev->rail_len;
        speed_ok = vx * k->c0 + vy * k->s0 - sqrt(v > 0.0 ? v : 0.0);
        return speed_ok < along ? speed_ok : along;
    }
    case RK_G_APOGEE:
        return ev->frame == 0 ? y[1] : y[0] * sin(y[1]);
    case RK_G_LANDING:
        return y[3];
    case RK_G_LEAVE: /* y[2], y[3]: x, h in both frames */
        return y[2] * k->c0 + y[3] * k->s0 - ev->rail_len;
    default:
        return y[3] - ev->watch;
    }
}

/* "after" of stepper._locate: g has left the side of g(step start) (sign sgn of it) */
static int after(int sgn, double v) { return sgn < 0 ? v >= 0.0 : (sgn > 0 ? v <= 0.0 : v < 0.0); }

typedef struct {
    const RkParams *k;
    const RkTableau *tb;
    const RkEventSpec *ev;
    int frame, herm;
    double t, h;
    const double *y, *k1, *yn, *kn;
    double (*kk)[RK_NS];
} Locator;

/* g at step length c: on the step's cubic Hermite interpolant (herm; the planar components, the
 * cross-range pair from the step start), or on the method's own step of length c (state in yc) */
static double loc_g(Locator *L, double c, double *yc)
{
    double yy[RK_NS], fr[8], err[RK_NS];
    int j;
    if (L->herm) {
        double s_ = c / L->h, s2 = s_ * s_, s3 = s_ * s_ * s_;
        double h00 = 2 * s3 - 3 * s2 + 1, h10 = (s3 - 2 * s2 + s_) * L->h, h01 = -2 * s3 + 3 * s2, h11 = (s3 - s2) * L->h;
        for (j = 0; j < 5; j++) yy[j] = h00 * L->y[j] + h10 * L->k1[j] + h01 * L->yn[j] + h11 * L->kn[j];
        yy[5] = L->y[5]; yy[6] = L->y[6];
        return rk_g_event(L->k, L->ev, L->t + c, yy);
    }
    rk_step(L->k, L->tb, L->frame, L->t, L->y, c, L->kk, yc, fr, err);
    return rk_g_event(L->k, L->ev, L->t + c, yc);
}

/* stepper._illinois, statement for statement; the found state in pb (true steps only) */
static double illinois(Locator *L, double a, double b, double ga, double gb, int sgn, double tol,
                       double *pb, int have_pb, double first, int have_first)
{
    int side = 0, it, j;
    double pc[RK_NS] = {0}, pn[RK_NS] = {0};
    for (it = 0; it < 100; it++) {
        double c, gc;
        if (b - a <= tol) break;
        if (have_first && a < first && first < b) { c = first; have_first = 0; }
        else c = gb != ga ? b - gb * (b - a) / (gb - ga) : 0.5 * (a + b);
        if (!(a < c && c < b)) c = 0.5 * (a + b);
        gc = loc_g(L, c, pc);
        if (after(sgn, gc)) {
            b = c; gb = gc;
            for (j = 0; j < RK_NS; j++) pb[j] = pc[j];
            have_pb = 1;
            if (side == -1) ga *= 0.5;
            side = -1;
            if (c - tol > a) {
                double gn = loc_g(L, c - tol, pn);
                if (!after(sgn, gn)) break; /* root in [c - tol, c] */
                b = c - tol; gb = gn;
                have_pb = 0;
            }
        } else {
            a = c; ga = gc;
            if (side == 1) gb *= 0.5;
            side = 1;
            if (c + tol < b) {
                double gn = loc_g(L, c + tol, pn);
                if (after(sgn, gn)) {
                    for (j = 0; j < RK_NS; j++) pb[j] = pn[j];
                    return c + tol; /* root in [c, c + tol] */
                }
                a = c + tol; ga = gn;
            }
        }
    }
    if (!have_pb && !L->herm) loc_g(L, b, pb);
    return b;
}


double rk_locate(const RkParams *p, const RkTableau *tb, const RkEventSpec *ev, int frame, double t,
                 const double *y, double h, const double *k1, double g0, double g1, const double *yn,
                 const double *kn, double *yb)
{
    int sgn, j;
    double kk[RK_MAXS + 1][RK_NS], yc0[RK_NS], c0, gc0, a, ga, b, gb, eps, lo, hi, slope, first = 0.0;
    Locator L;
    for (j = 0; j < RK_NS; j++) kk[0][j] = k1[j];
    sgn = g0 < 0.0 ? -1 : (g0 > 0.0 ? 1 : 0);
    L.k = p; L.tb = tb; L.ev = ev; L.frame = frame; L.t = t; L.h = h;
    L.y = y; L.k1 = kk[0]; L.yn = yn; L.kn = kn; L.kk = kk;
    L.herm = 1;
    c0 = illinois(&L, 0.0, h, g0, g1, sgn, 1e-7 * h, yb, 0, 0.0, 0);
    L.herm = 0;
    gc0 = loc_g(&L, c0, yc0);
    if (after(sgn, gc0)) { a = 0.0; ga = g0; b = c0; gb = gc0; for (j = 0; j < RK_NS; j++) yb[j] = yc0[j]; }
    else { a = c0; ga = gc0; b = h; gb = g1; for (j = 0; j < RK_NS; j++) yb[j] = yn[j]; }
    eps = 1e-6 * h;
    hi = h < c0 + eps ? h : c0 + eps;
    lo = c0 - eps > 0.0 ? c0 - eps : 0.0;
    L.herm = 1;
    slope = (loc_g(&L, hi, NULL) - loc_g(&L, lo, NULL)) / (hi - lo);
    L.herm = 0;
    if (slope != 0.0) first = c0 - gc0 / slope;
    return illinois(&L, a, b, ga, gb, sgn, 1e-13 * (fabs(t) > 1.0 ? fabs(t) : 1.0), yb, 1, first, slope != 0.0);
}

/* The plain steps of FlightStepper.step, in a loop: inside one stage segment, with constant inputs.
 * Each step is the one step() takes (the same step ends: the segment's end, t_limit, thrust knots,
 * the fixed grid or rk45's error control, in the same arithmetic; held on the pad, the position
 * kept), so the states are the ones step() returns.  The loop stops before any step that step()
 * treats specially (liftoff, rail exit, the hold's end, an apogee, landing or watched-altitude
 * crossing inside it, a heading to align, a step-size underflow, a zero rk45 step proposal) and
 * after a step reaching the segment's end or t_stop (<= t_limit): the caller takes that step with
 * step().  dt: the fixed step (euler, rk4) or rk45's largest step (<= 0: none); watch: NaN for none.
 * rows: NULL or room for n_max rows of the 22 numbers t, y (7), forces (8), segment, on_rail, moved,
 * past_apogee, landed, lifted_off (simulate's trajectory rows).  Returns the number of steps. */
int rk_run(const RkParams *self, const RkRunArgs *A, RkRunState *S)
{
    const RkConst *K = self->k;
    const RkTableau *tb = &K->tab[A->method];
    int adaptive = tb->has_e && tb->fsal, count = 0, j, frame = A->frame;
    double t = S->t, y[RK_NS], k[RK_MAXS + 1][RK_NS], fr[8], h_next = S->h_next, max_alt = S->max_alt;
    double yn[RK_NS], frn[8], err[RK_NS], dt = A->dt, rtol = A->rtol, atol = A->atol;
    double seg_end = A->seg_end, t_limit = A->t_limit, t_stop = A->t_stop, watch = A->watch;
    RkEventSpec rail;
    rail.kind = RK_G_RAIL; rail.frame = frame; rail.watch = 0.0; rail.rail_len = A->rail_len; rail.ls = A->ls;
    for (j = 0; j < RK_NS; j++) { y[j] = S->y[j]; k[0][j] = S->k1[j]; }
    for (j = 0; j < 8; j++) fr[j] = S->fr[j];
    while (count < A->n_max && t < seg_end && t < t_limit && t < t_stop) {
        double t_cap = seg_end < t_limit ? seg_end : t_limit, h, t_new, hn = h_next;
        if (!self->on_rail && frame == 1 && fr[7] != 0.0) {
            double vh = y[0] * cos(y[1]);
            if (-K->V_HOLD < vh && vh < K->V_HOLD && (y[0] > K->V_HOLD || y[0] < -K->V_HOLD)) break; /* _align_heading */
        }
        if (A->nk) {
            int i = rk_bisect_right(A->knots, A->nk, t + 1e-12 * (t > 1.0 ? t : 1.0));
            if (i < A->nk && A->knots[i] < t_cap) t_cap = A->knots[i];
        }
        if (adaptive) {
            /* stepper._adaptive_step */
            double hh = h_next, norm;
            int ok = 0;
            if (hh == 0.0) break;
            if (dt > 0.0 && hh > dt) hh = dt;
            for (;;) {
                int clipped = t + hh >= t_cap;
                double h_try = clipped ? t_cap - t : hh, q;
                rk_step(self, tb, frame, t, y, h_try, k, yn, frn, err);
                norm = rk_error_norm(frame, y, yn, err, rtol, atol);
                if (norm <= 1.0) {
                    double factor = 10.0, grown, keep = clipped ? hh : 0.0;
                    if (norm != 0.0) { q = 0.9 * pow(norm, -0.2); factor = q < 10.0 ? q : 10.0; }
                    grown = h_try * factor;
                    hn = keep > grown ? keep : grown;
                    h = h_try;
                    ok = 1;
                    break;
                }
                q = 0.9 * pow(norm, -0.2);
                hh = h_try * (q > 0.2 ? q : 0.2);
                if (hh < 1e-12 * (fabs(t) > 1.0 ? fabs(t) : 1.0)) break; /* step() raises */
            }
            if (!ok) break;
            for (j = 0; j < RK_NS; j++) k[RK_MAXS][j] = k[tb->s][j];
        } else {
            double t_grid = (double)((long long)(t / dt + 1e-7) + 1) * dt;
            if (t_grid - t < 1e-9 * dt) t_grid += dt;
            h = (t_grid < t_cap ? t_grid : t_cap) - t;
            rk_step(self, tb, frame, t, y, h, k, yn, frn, err);
            rk_deriv(self, frame, t + h, yn, k[RK_MAXS], frn);
        }
        t_new = t + h;
        /* state events inside the step: step() locates them (k[3] is dz/dt in both frames) */
        if (self->on_rail && !A->moved) {
            if (k[RK_MAXS][2] * self->c0 + k[RK_MAXS][3] * self->s0 > 0.0) break; /* liftoff */
            /* still held on the pad (thrust below weight): only propellant changes */
            yn[0] = y[0]; yn[1] = y[1]; yn[2] = y[2]; yn[3] = y[3]; yn[5] = y[5]; yn[6] = y[6];
            rk_deriv(self, frame, t_new, yn, k[RK_MAXS], frn);
        } else if (self->on_rail) {
            /* leaving the rail, then the end of the hold: step() locates both */
            if (y[2] * self->c0 + y[3] * self->s0 < rail.rail_len
                && yn[2] * self->c0 + yn[3] * self->s0 >= rail.rail_len) break;
            if (rk_g_event(self, &rail, t_new, yn) >= 0.0) break;
        } else {
            if (!A->past && k[0][3] > 0.0 && k[RK_MAXS][3] <= 0.0) break;
            if (!isnan(watch) && A->past && y[3] > watch && watch >= yn[3]) break;
            if (yn[3] < 0.0 && 0.0 <= y[3]) break;
        }
        if (seg_end - t_new < 1e-12 * (t_new > 1.0 ? t_new : 1.0)) t_new = seg_end;
        if (yn[3] > max_alt) max_alt = yn[3];
        t = t_new;
        h_next = hn;
        for (j = 0; j < RK_NS; j++) { y[j] = yn[j]; k[0][j] = k[RK_MAXS][j]; }
        for (j = 0; j < 8; j++) fr[j] = frn[j];
        if (A->stats) rk_row_stats(A->stats, frame, t, y, fr);
        if (A->rows) {
            double *r = A->rows + RK_ROW * (size_t)count;
            r[0] = t;
            for (j = 0; j < RK_NS; j++) r[1 + j] = y[j];
            for (j = 0; j < 8; j++) r[8 + j] = fr[j];
            r[16] = A->seg_i; r[17] = self->on_rail; r[18] = A->moved; r[19] = A->past; r[20] = 0.0; r[21] = 1.0;
        }
        count++;
    }
    if (count) {
        S->t = t; S->max_alt = max_alt; S->h_next = h_next;
        for (j = 0; j < RK_NS; j++) { S->y[j] = y[j]; S->k1[j] = k[0][j]; }
        for (j = 0; j < 8; j++) S->fr[j] = fr[j];
    }
    return count;
}

void rk_row_stats_init(RkRowStats *s)
{
    s->open_t = NAN;
    s->max_speed = s->max_mach = s->max_q = s->max_alt = s->acc_before = s->acc_after = -INFINITY;
    s->n_rows = s->n_after = 0;
}

/* flight/simulate.py _pack and _summary, per row: the speed from the frame's state, the
 * acceleration magnitude split at the first opening (rows at or before its time count before) */
void rk_row_stats(RkRowStats *s, int frame, double t, const double *y, const double *fr)
{
    double vx, vy, vc, speed, acc;
    if (frame == 0) {
        vx = y[0]; vy = y[1]; vc = y[5];
    } else {
        double vh = y[0] * cos(y[1]);
        vx = vh * cos(y[5]); vy = y[0] * sin(y[1]); vc = vh * sin(y[5]);
    }
    speed = sqrt(vx * vx + vy * vy + vc * vc);
    acc = sqrt(fr[0] * fr[0] + fr[1] * fr[1] + fr[7] * fr[7]);
    if (speed > s->max_speed) s->max_speed = speed;
    if (fr[5] > s->max_mach) s->max_mach = fr[5];
    if (fr[6] > s->max_q) s->max_q = fr[6];
    if (y[3] > s->max_alt) s->max_alt = y[3];
    if (isnan(s->open_t) || t <= s->open_t) {
        if (acc > s->acc_before) s->acc_before = acc;
    } else {
        if (acc > s->acc_after) s->acc_after = acc;
        s->n_after++;
    }
    s->n_rows++;
}
