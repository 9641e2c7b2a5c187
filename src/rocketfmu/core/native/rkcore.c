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

/* A 2-D table of nm Mach knots dm and nz rows at dz (rows concatenated in dc) at (mach, h): linear in
 * Mach within the two rows about h, then linear in h, held past the ends (core/model.py _cd_rows) */
static double cd_table(const double *dm, int nm, const double *dc, const double *dz, int nz, double mach, double h)
{
    int j, r, o;
    double fm, fz, lo, hi;
    if (mach <= dm[0]) { j = 0; fm = 0.0; }
    else if (mach >= dm[nm - 1]) { j = nm - 1; fm = 0.0; }
    else { j = (int)rk_bisect_right(dm, nm, mach) - 1; fm = (mach - dm[j]) / (dm[j + 1] - dm[j]); }
    if (h <= dz[0]) { r = 0; fz = 0.0; }
    else if (h >= dz[nz - 1]) { r = nz - 1; fz = 0.0; }
    else { r = (int)rk_bisect_right(dz, nz, h) - 1; fz = (h - dz[r]) / (dz[r + 1] - dz[r]); }
    o = r * nm + j;
    lo = fm != 0.0 ? dc[o] + (dc[o + 1] - dc[o]) * fm : dc[o];
    if (fz == 0.0) return lo;
    o += nm;
    hi = fm != 0.0 ? dc[o] + (dc[o + 1] - dc[o]) * fm : dc[o];
    return lo + (hi - lo) * fz;
}

double rk_cd_table(const double *dm, int nm, const double *dc, const double *dz, int nz, double mach, double h)
{
    return cd_table(dm, nm, dc, dz, nz, mach, h);
}

/* Cd of a 2-D drag table at a Mach number and an altitude h (m AGL) */
static double cd_rows(const RkParams *k, double mach, double h)
{
    return cd_table(k->dm, k->nd, k->dc, k->dz, k->nz, mach, h);
}

/* What forces and forces_attitude share (core/model.py _aero): thrust N, mdot kg/s, gravity m/s^2,
 * the air-relative velocity downrange and cross-range (m/s; its vertical component is vy), the
 * airspeed m/s, Cd (scaled; with the air brakes open the effective Cd on the rocket's area), Mach,
 * dynamic pressure Pa, kk = q (Cd A + CdA_extra) / (m va) 1/s. */
typedef struct {
    double thrust, mdot, g, vax, vac, va, cd, mach, q, kk;
} Aero;

#if defined(__GNUC__)
#define RK_INLINE static inline __attribute__((always_inline))
#else
#define RK_INLINE static inline
#endif

RK_INLINE void aero(const RkParams *k, double t, double m, double vx, double vy, double vc, double h, Aero *o)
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
        if (!k->has_brake) {
            kk = va > 0.0 ? q * (cd * k->area + k->cda) / (m * va) : 0.0;
        } else {
            /* the air brakes open: their drag area adds to the rocket's or replaces it; cd reported
             * as the effective Cd on the rocket's area */
            double cda = cd_table(k->bm, k->nbm, k->bc, k->bl, k->nbl, mach, k->brake_level) * k->brake_area;
            if (!k->brake_override) cda = cd * k->area + cda;
            cd = cda / k->area;
            kk = va > 0.0 ? q * (cda + k->cda) / (m * va) : 0.0;
        }
    } else {
        mach = cd = q = kk = 0.0;
    }
    o->thrust = thrust; o->mdot = mdot; o->g = g; o->vax = vax; o->vac = vac; o->va = va; o->cd = cd;
    o->mach = mach; o->q = q; o->kk = kk;
}

/* The point mass' accelerations from the aero part (core/model.py forces after _aero) */
RK_INLINE void point_mass(const RkParams *k, const Aero *A, double m, double vx, double vy, double vc, double *out)
{
    double thrust = A->thrust, kk = A->kk, g = A->g, vax = A->vax, vac = A->vac, va = A->va;
    out[2] = A->mdot; out[3] = thrust; out[4] = A->cd; out[5] = A->mach; out[6] = A->q;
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

/* forces(): out = ax, ay, mdot, thrust, cd, mach, q, ac (core/model.py forces) */
void rk_forces(const RkParams *k, double t, double m, double vx, double vy, double vc, double h, double *out)
{
    Aero A;
    aero(k, t, m, vx, vy, vc, h, &A);
    point_mass(k, &A, m, vx, vy, vc, out);
}

/* core/model.py forces_attitude: out = forces' 8, alpha (rad), va (m/s), dw/dt (3, rad/s^2); with
 * alpha 0 the angle of attack (an output only, no rate depends on it) is left NaN: a Runge-Kutta
 * step's inner stages do not need it */
RK_INLINE void forces_attitude(const RkParams *k, double t, double m, double vx, double vy, double vc, double h,
                               double nx, double ny, double nc, double wx, double wy, double wc, double *out,
                               const int alpha)
{
    Aero A;
    double inv, s0, s1, s2, mp, xcg, inertia, tm, vax, vac, va, kk, g;
    aero(k, t, m, vx, vy, vc, h, &A);
    vax = A.vax; vac = A.vac; va = A.va; kk = A.kk; g = A.g;
    inv = 1.0 / sqrt(nx * nx + ny * ny + nc * nc);
    nx *= inv;
    ny *= inv;
    nc *= inv;
    if (k->att_n == 1) {
        s0 = k->att_s0[0]; s1 = k->att_s1[0]; s2 = k->att_s2[0];
    } else {
        /* core/model.py _att_sums: linear between the Mach knots, held past the ends */
        const double *mk = k->att_mach, *t0 = k->att_s0, *t1 = k->att_s1, *t2 = k->att_s2;
        int n = k->att_n;
        double mach = A.mach;
        if (mach <= mk[0]) { s0 = t0[0]; s1 = t1[0]; s2 = t2[0]; }
        else if (mach >= mk[n - 1]) { s0 = t0[n - 1]; s1 = t1[n - 1]; s2 = t2[n - 1]; }
        else {
            int i = rk_bisect_right(mk, n, mach), j = i - 1;
            double f = (mach - mk[i - 1]) / (mk[i] - mk[i - 1]);
            s0 = t0[j] + (t0[i] - t0[j]) * f;
            s1 = t1[j] + (t1[i] - t1[j]) * f;
            s2 = t2[j] + (t2[i] - t2[j]) * f;
        }
    }
    mp = m - k->att_md;
    if (mp < 0.0) mp = 0.0;
    xcg = (k->att_m1d + mp * k->att_xp) / m;
    inertia = k->att_jd + mp * k->att_kp - m * xcg * xcg;
    tm = A.thrust / m;
    out[2] = A.mdot; out[3] = A.thrust; out[4] = A.cd; out[5] = A.mach; out[6] = A.q; out[9] = va;
    if (va > 0.0 && A.q > 0.0) {
        double vd = nx * vax + ny * vy + nc * vac;
        double px = vax - vd * nx, py = vy - vd * ny, pc = vac - vd * nc;
        double qa = A.q * k->att_aref;
        double fn = qa * s0 / (m * va);
        double cr = qa * (s1 - s0 * xcg) / (va * inertia);
        double cw = qa * (s2 - 2.0 * xcg * s1 + xcg * xcg * s0) / (va * inertia);
        out[0] = tm * nx - kk * vax - fn * px;
        out[1] = tm * ny - kk * vy - fn * py - g;
        out[7] = tm * nc - kk * vac - fn * pc;
        out[8] = alpha ? atan2(sqrt(px * px + py * py + pc * pc), vd) : NAN;
        out[10] = cr * (ny * vac - nc * vy) - cw * wx;
        out[11] = cr * (nc * vax - nx * vac) - cw * wy;
        out[12] = cr * (nx * vy - ny * vax) - cw * wc;
        return;
    }
    out[0] = tm * nx - kk * vax;
    out[1] = tm * ny - kk * vy - g;
    out[7] = tm * nc - kk * vac;
    out[8] = 0.0;
    out[10] = out[11] = out[12] = 0.0;
}

void rk_forces_attitude(const RkParams *k, double t, double m, double vx, double vy, double vc, double h,
                        double nx, double ny, double nc, double wx, double wy, double wc, double *out)
{
    forces_attitude(k, t, m, vx, vy, vc, h, nx, ny, nc, wx, wy, wc, out, 1);
}

/* core/model.py _attitude_rates: the forces with the angle of attack and the airspeed (fr, RK_NF)
 * and the axis' 6 rates (dn/dt = w x n, dw/dt) of an attitude state y */
RK_INLINE void attitude_rates(const RkParams *k, double t, const double *y, double m, double vx, double vy,
                              double vc, double h, double *fr, double *rates, const int alpha)
{
    double nx = y[7], ny = y[8], nc = y[9], ox = y[10], oy = y[11], oc = y[12];
    if (!k->has_att) {
        /* the axis held: forces, then _held_alpha (the rail's axis on the rail; under a parachute both 0) */
        Aero A;
        aero(k, t, m, vx, vy, vc, h, &A);
        point_mass(k, &A, m, vx, vy, vc, fr);
        if (!k->on_rail) {
            fr[8] = 0.0; fr[9] = 0.0;
        } else if (A.va <= 0.0) {
            fr[8] = 0.0; fr[9] = A.va;
        } else {
            double va = A.va, vd = (nx * A.vax + ny * vy + nc * A.vac) / sqrt(nx * nx + ny * ny + nc * nc);
            double d = va * va - vd * vd;
            if (!(d > 0.0)) d = 0.0; /* max(0.0, d) */
            fr[8] = atan2(sqrt(d), vd); fr[9] = va;
        }
        rates[0] = rates[1] = rates[2] = rates[3] = rates[4] = rates[5] = 0.0;
        return;
    }
    {
        double o[13];
        int j;
        forces_attitude(k, t, m, vx, vy, vc, h, nx, ny, nc, ox, oy, oc, o, alpha);
        for (j = 0; j < RK_NF; j++) fr[j] = o[j];
        rates[0] = oy * nc - oc * ny;
        rates[1] = oc * nx - ox * nc;
        rates[2] = ox * ny - oy * nx;
        rates[3] = o[10]; rates[4] = o[11]; rates[5] = o[12];
    }
}

/* frame 0 = xy, 1 = pp (core/model.py derivatives_xy / derivatives_pp, and with attitude (ns 13)
 * derivatives_xy_attitude / derivatives_pp_attitude); alpha 0: no angle of attack (forces_attitude) */
RK_INLINE void deriv(const RkParams *k, int frame, double t, const double *y, double *dy, double *fr, const int alpha)
{
    const RkConst *K = k->k;
    int att = k->ns != RK_NS;
    if (frame == 0) {
        if (att) attitude_rates(k, t, y, y[4], y[0], y[1], y[5], y[3], fr, dy + 7, alpha);
        else rk_forces(k, t, y[4], y[0], y[1], y[5], y[3], fr);
        dy[0] = fr[0]; dy[1] = fr[1]; dy[2] = y[0]; dy[3] = y[1]; dy[4] = -fr[2]; dy[5] = fr[7]; dy[6] = y[5];
    } else {
        double speed = y[0], c = cos(y[1]), s = sin(y[1]), cp = cos(y[5]), sp = sin(y[5]);
        double vh = speed * c, vx = vh * cp, vc = vh * sp, vy = speed * s, ax, ay, ac, ah;
        if (att) attitude_rates(k, t, y, y[4], vx, vy, vc, y[3], fr, dy + 7, alpha);
        else rk_forces(k, t, y[4], vx, vy, vc, y[3], fr);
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

void rk_deriv(const RkParams *k, int frame, double t, const double *y, double *dy, double *fr)
{
    deriv(k, frame, t, y, dy, fr, 1);
}

/* rk_deriv for a Runge-Kutta step's inner stage: no angle of attack (kept out of line, as rk_deriv) */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static void stage_deriv(const RkParams *k, int frame, double t, const double *y, double *dy, double *fr)
{
    deriv(k, frame, t, y, dy, fr, 0);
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

/* the step over n components (n a constant at each call: the loops unroll as for a fixed size) */
RK_INLINE void step_n(const RkParams *self, const RkTableau *tb, int frame, double t, const double *y, double h,
                      double k[RK_MAXS + 1][RK_NSA], double *yn, double *fr, double *err, const int n)
{
    double yi[RK_NSA], acc[RK_NSA];
    int i, j, q;
    /* core/integrators.py's compiled step skips zero coefficients: sums over the nonzero ones, each
     * component's terms in the full sum's order (the loop over components inside vectorizes) */
    for (i = 1; i < tb->s; i++) {
        const int na = tb->na[i], *ix = tb->ai[i];
        const double *ar = tb->a[i];
        if (!na) {
            for (j = 0; j < n; j++) yi[j] = y[j];
        } else {
            for (j = 0; j < n; j++) acc[j] = 0.0;
            for (q = 0; q < na; q++) {
                const double a = ar[ix[q]], *kl = k[ix[q]];
                for (j = 0; j < n; j++) acc[j] += a * kl[j];
            }
            for (j = 0; j < n; j++) yi[j] = y[j] + h * acc[j];
        }
        stage_deriv(self, frame, t + tb->c[i] * h, yi, k[i], fr);
    }
    for (j = 0; j < n; j++) acc[j] = 0.0;
    for (q = 0; q < tb->nb; q++) {
        const double b = tb->b[tb->bi[q]], *kl = k[tb->bi[q]];
        for (j = 0; j < n; j++) acc[j] += b * kl[j];
    }
    for (j = 0; j < n; j++) yn[j] = y[j] + h * acc[j];
    if (tb->fsal) rk_deriv(self, frame, t + h, yn, k[tb->s], fr);
    if (tb->has_e) {
        for (j = 0; j < n; j++) acc[j] = 0.0;
        for (q = 0; q < tb->ne; q++) {
            const double e = tb->e[tb->ei[q]], *kl = k[tb->ei[q]];
            for (j = 0; j < n; j++) acc[j] += e * kl[j];
        }
        for (j = 0; j < n; j++) err[j] = h * acc[j];
    }
}

void rk_step(const RkParams *self, const RkTableau *tb, int frame, double t, const double *y, double h,
             double k[RK_MAXS + 1][RK_NSA], double *yn, double *fr, double *err)
{
    if (self->ns == RK_NS) step_n(self, tb, frame, t, y, h, k, yn, fr, err, RK_NS);
    else step_n(self, tb, frame, t, y, h, k, yn, fr, err, RK_NSA);
}

/* |(a, b)| as sqrt(a^2 + b^2) (stepper._norm2 the same): a state's or error's components are far
 * from overflow, and libm's hypot cost a twentieth of a step */
RK_INLINE double norm2(double a, double b)
{
    return sqrt(a * a + b * b);
}

/* stepper._error_norm: sqrt(mean((err / (atol + rtol max(|y|, |y_new|)))^2)) over the 5 planar
 * quantities, each cross-range component joined to its partner as a vector; with attitude (ns 13)
 * two more terms in the same sum (still divided by 5): the axis' error as one vector against its
 * unit length, the angular velocity's as one vector against its magnitude. */
double rk_error_norm(int frame, int ns, const double *y, const double *yn, const double *err, double rtol,
                     double atol)
{
    double norm = 0.0, e5[5], a5[5], b5[5];
    int j, jp = frame == 0 ? 0 : 1;
    for (j = 0; j < 5; j++) { e5[j] = err[j]; a5[j] = y[j]; b5[j] = yn[j]; }
    e5[jp] = norm2(err[jp], err[5]); a5[jp] = norm2(y[jp], y[5]); b5[jp] = norm2(yn[jp], yn[5]);
    e5[2] = norm2(err[2], err[6]); a5[2] = norm2(y[2], y[6]); b5[2] = norm2(yn[2], yn[6]);
    if (y[5] != 0.0 || y[6] != 0.0 || yn[5] != 0.0 || yn[6] != 0.0) {
        /* cross-range motion: positions against the distance from the pad (stepper._error_norm) */
        a5[2] = norm2(a5[2], y[3]); b5[2] = norm2(b5[2], yn[3]);
        if (jp == 0) { a5[0] = norm2(a5[0], y[1]); b5[0] = norm2(b5[0], yn[1]); }
    }
    for (j = 0; j < 5; j++) {
        double ay = fabs(a5[j]), ab = fabs(b5[j]);
        double sc = atol + rtol * (ay > ab ? ay : ab);
        norm += (e5[j] / sc) * (e5[j] / sc);
    }
    if (ns > RK_NS) {
        /* squares as products (stepper._error_norm the same): pow(x, 2.0) cost a tenth of a step */
        double en = sqrt(err[7] * err[7] + err[8] * err[8] + err[9] * err[9]);
        double ew = sqrt(err[10] * err[10] + err[11] * err[11] + err[12] * err[12]);
        double aw = sqrt(y[10] * y[10] + y[11] * y[11] + y[12] * y[12]);
        double bw = sqrt(yn[10] * yn[10] + yn[11] * yn[11] + yn[12] * yn[12]);
        double sc = atol + rtol * 1.0;
        norm += (en / sc) * (en / sc);
        sc = atol + rtol * (aw > bw ? aw : bw);
        norm += (ew / sc) * (ew / sc);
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
    double (*kk)[RK_NSA];
} Locator;

/* g at step length c: on the step's cubic Hermite interpolant (herm; the planar components, the
 * rest (the cross-range pair, the axis) from the step start), or on the method's own step of length
 * c (state in yc) */
static double loc_g(Locator *L, double c, double *yc)
{
    double yy[RK_NSA], fr[RK_NF], err[RK_NSA];
    int j;
    if (L->herm) {
        double s_ = c / L->h, s2 = s_ * s_, s3 = s_ * s_ * s_;
        double h00 = 2 * s3 - 3 * s2 + 1, h10 = (s3 - 2 * s2 + s_) * L->h, h01 = -2 * s3 + 3 * s2, h11 = (s3 - s2) * L->h;
        for (j = 0; j < 5; j++) yy[j] = h00 * L->y[j] + h10 * L->k1[j] + h01 * L->yn[j] + h11 * L->kn[j];
        for (j = 5; j < L->k->ns; j++) yy[j] = L->y[j];
        return rk_g_event(L->k, L->ev, L->t + c, yy);
    }
    rk_step(L->k, L->tb, L->frame, L->t, L->y, c, L->kk, yc, fr, err);
    return rk_g_event(L->k, L->ev, L->t + c, yc);
}

/* stepper._illinois, statement for statement; the found state in pb (true steps only) */
static double illinois(Locator *L, double a, double b, double ga, double gb, int sgn, double tol,
                       double *pb, int have_pb, double first, int have_first)
{
    int side = 0, it, j, ns = L->k->ns;
    double pc[RK_NSA] = {0}, pn[RK_NSA] = {0};
    for (it = 0; it < 100; it++) {
        double c, gc;
        if (b - a <= tol) break;
        if (have_first && a < first && first < b) { c = first; have_first = 0; }
        else c = gb != ga ? b - gb * (b - a) / (gb - ga) : 0.5 * (a + b);
        if (!(a < c && c < b)) c = 0.5 * (a + b);
        gc = loc_g(L, c, pc);
        if (after(sgn, gc)) {
            b = c; gb = gc;
            for (j = 0; j < ns; j++) pb[j] = pc[j];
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
                    for (j = 0; j < ns; j++) pb[j] = pn[j];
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
    int sgn, j, ns = p->ns;
    double kk[RK_MAXS + 1][RK_NSA], yc0[RK_NSA], c0, gc0, a, ga, b, gb, eps, lo, hi, slope, first = 0.0;
    Locator L;
    for (j = 0; j < ns; j++) kk[0][j] = k1[j];
    sgn = g0 < 0.0 ? -1 : (g0 > 0.0 ? 1 : 0);
    L.k = p; L.tb = tb; L.ev = ev; L.frame = frame; L.t = t; L.h = h;
    L.y = y; L.k1 = kk[0]; L.yn = yn; L.kn = kn; L.kk = kk;
    L.herm = 1;
    c0 = illinois(&L, 0.0, h, g0, g1, sgn, 1e-7 * h, yb, 0, 0.0, 0);
    L.herm = 0;
    gc0 = loc_g(&L, c0, yc0);
    if (after(sgn, gc0)) { a = 0.0; ga = g0; b = c0; gb = gc0; for (j = 0; j < ns; j++) yb[j] = yc0[j]; }
    else { a = c0; ga = gc0; b = h; gb = g1; for (j = 0; j < ns; j++) yb[j] = yn[j]; }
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
 * rows: NULL or room for n_max rows of the RK_ROW_LEN(ns) numbers t, y (ns: 7, or 13 with attitude),
 * forces (8, or 10 with attitude), segment, on_rail, moved, past_apogee, landed, lifted_off (simulate's
 * trajectory rows: 22 or 30 numbers).  Returns the number of steps. */
int rk_run(const RkParams *self, const RkRunArgs *A, RkRunState *S)
{
    const RkConst *K = self->k;
    const RkTableau *tb = &K->tab[A->method];
    int adaptive = tb->has_e && tb->fsal, count = 0, j, frame = A->frame, ns = self->ns, nf = RK_NF_OF(ns);
    int row = RK_ROW_LEN(ns);
    double t = S->t, y[RK_NSA], k[RK_MAXS + 1][RK_NSA], fr[RK_NF], h_next = S->h_next, max_alt = S->max_alt;
    double yn[RK_NSA], frn[RK_NF], err[RK_NSA], dt = A->dt, rtol = A->rtol, atol = A->atol;
    double seg_end = A->seg_end, t_limit = A->t_limit, t_stop = A->t_stop, watch = A->watch;
    RkEventSpec rail;
    rail.kind = RK_G_RAIL; rail.frame = frame; rail.watch = 0.0; rail.rail_len = A->rail_len; rail.ls = A->ls;
    for (j = 0; j < ns; j++) { y[j] = S->y[j]; k[0][j] = S->k1[j]; }
    for (j = 0; j < nf; j++) fr[j] = S->fr[j];
    while (count < A->n_max && t < seg_end && t < t_limit && t < t_stop) {
        double t_cap = seg_end < t_limit ? seg_end : t_limit, h, t_new, hn = h_next, tried = 0.0;
        int stop;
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
            if (S->hint && t == S->t && h_next == S->hint_from && t_cap == S->hint_cap) {
                /* this step's accepted try, from the run (or step()) that stopped here before */
                hh = S->hint_h; h = S->hint_hacc; hn = S->hint_hn;
                for (j = 0; j < ns; j++) { yn[j] = S->hint_y[j]; k[RK_MAXS][j] = S->hint_k[j]; }
                for (j = 0; j < nf; j++) frn[j] = S->hint_fr[j];
                ok = 2;
            }
            S->hint = 0;
            while (!ok) {
                int clipped = t + hh >= t_cap;
                double h_try = clipped ? t_cap - t : hh, q;
                rk_step(self, tb, frame, t, y, h_try, k, yn, frn, err);
                norm = rk_error_norm(frame, ns, y, yn, err, rtol, atol);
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
            if (ok == 1) for (j = 0; j < ns; j++) k[RK_MAXS][j] = k[tb->s][j];
            tried = hh;
        } else {
            double t_grid = (double)((long long)(t / dt + 1e-7) + 1) * dt;
            if (t_grid - t < 1e-9 * dt) t_grid += dt;
            h = (t_grid < t_cap ? t_grid : t_cap) - t;
            rk_step(self, tb, frame, t, y, h, k, yn, frn, err);
            rk_deriv(self, frame, t + h, yn, k[RK_MAXS], frn);
        }
        t_new = t + h;
        /* state events inside the step: step() locates them (k[3] is dz/dt in both frames) */
        stop = 0;
        if (self->on_rail && !A->moved) {
            if (k[RK_MAXS][2] * self->c0 + k[RK_MAXS][3] * self->s0 > 0.0) {
                stop = 1; /* liftoff */
            } else {
                /* still held on the pad (thrust below weight): only propellant changes */
                for (j = 0; j < ns; j++) if (j != 4) yn[j] = y[j];
                rk_deriv(self, frame, t_new, yn, k[RK_MAXS], frn);
            }
        } else if (self->on_rail) {
            /* leaving the rail, then the end of the hold: step() locates both */
            stop = (y[2] * self->c0 + y[3] * self->s0 < rail.rail_len
                    && yn[2] * self->c0 + yn[3] * self->s0 >= rail.rail_len) || rk_g_event(self, &rail, t_new, yn) >= 0.0;
        } else {
            stop = (!A->past && k[0][3] > 0.0 && k[RK_MAXS][3] <= 0.0)
                   || (!isnan(watch) && A->past && y[3] > watch && watch >= yn[3]) || (yn[3] < 0.0 && 0.0 <= y[3]);
        }
        if (stop) {
            if (adaptive) {
                /* step() takes this step next: hand it the accepted try */
                S->hint = 1; S->hint_from = h_next; S->hint_cap = t_cap; S->hint_h = tried; S->hint_hacc = h;
                S->hint_hn = hn;
                for (j = 0; j < ns; j++) { S->hint_y[j] = yn[j]; S->hint_k[j] = k[RK_MAXS][j]; }
                for (j = 0; j < nf; j++) S->hint_fr[j] = frn[j];
            }
            break;
        }
        if (seg_end - t_new < 1e-12 * (t_new > 1.0 ? t_new : 1.0)) t_new = seg_end;
        if (yn[3] > max_alt) max_alt = yn[3];
        t = t_new;
        h_next = hn;
        for (j = 0; j < ns; j++) { y[j] = yn[j]; k[0][j] = k[RK_MAXS][j]; }
        for (j = 0; j < nf; j++) fr[j] = frn[j];
        if (A->stats) rk_row_stats(A->stats, frame, t, y, fr);
        if (A->rows) {
            double *r = A->rows + row * (size_t)count, *fl = r + 1 + ns + nf;
            r[0] = t;
            for (j = 0; j < ns; j++) r[1 + j] = y[j];
            for (j = 0; j < nf; j++) r[1 + ns + j] = fr[j];
            fl[0] = A->seg_i; fl[1] = self->on_rail; fl[2] = A->moved; fl[3] = A->past; fl[4] = 0.0; fl[5] = 1.0;
        }
        count++;
    }
    if (count) {
        S->t = t; S->max_alt = max_alt; S->h_next = h_next;
        for (j = 0; j < ns; j++) { S->y[j] = y[j]; S->k1[j] = k[0][j]; }
        for (j = 0; j < nf; j++) S->fr[j] = fr[j];
    }
    return count;
}

void rk_row_stats_init(RkRowStats *s)
{
    s->open_t = NAN;
    s->max_speed = s->max_mach = s->max_q = s->max_alt = s->acc_before = s->acc_after = -INFINITY;
    s->n_rows = s->n_after = 0;
    s->ns = RK_NS;
    s->rail_t = s->apo_t = s->aoa_t = s->aoa_h = s->last_t = NAN;
    s->max_aoa = -INFINITY;
    s->last_aoa = s->last_va = s->last_h = 0.0;
}

static void aoa_row(RkRowStats *s, double t, double aoa, double va, double h)
{
    if (!isnan(s->rail_t) && t >= s->rail_t && (isnan(s->apo_t) || t <= s->apo_t) && va >= RK_AOA_MIN_AIRSPEED
        && aoa > s->max_aoa) {
        s->max_aoa = aoa; s->aoa_t = t; s->aoa_h = h;
    }
}

void rk_row_stats_event(RkRowStats *s, int apogee, double t)
{
    if (apogee) {
        if (isnan(s->apo_t)) s->apo_t = t;
        return;
    }
    if (!isnan(s->rail_t)) return;
    s->rail_t = t;
    if (s->ns > RK_NS && !isnan(s->last_t)) aoa_row(s, s->last_t, s->last_aoa, s->last_va, s->last_h);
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
    if (s->ns > RK_NS) {
        s->last_t = t; s->last_aoa = fr[8]; s->last_va = fr[9]; s->last_h = y[3];
        aoa_row(s, t, fr[8], fr[9], y[3]);
    }
}
