/* The air-brake controller's apogee predictor in plain C99: see rkbrake.h. */
#include <math.h>
#include <string.h>
#include "rkbrake.h"

void rk_brake_predictor_setup(RkBrakePredictor *p, const RkModel *m, double layer_m)
{
    int i, last = m->nseg - 1;
    for (i = 0; i < m->nseg; i++)
        if (m->seg[i].kind == RK_SEG_FINAL) { last = i; break; }
    p->m = m;
    p->drag = &m->drag[m->seg[last].drag];
    p->mass = m->seg[last].mass_start;
    p->area = m->seg[last].area;
    p->cd_scale = m->cd_scale;
    p->layer_m = layer_m;
}

/* ApogeeController._air: density kg/m^3 and speed of sound m/s at h m AGL (AtmosphereTable.at) */
static void air(const RkModel *m, double h, double *rho, double *a)
{
    double z = m->site_m + h;
    const RkAirTable *t = &m->air;
    double s, f;
    int i;
    if (!m->has_air) { rk_atmosphere(&m->k, z, rho, a); return; }
    s = (z - t->z0) / t->dz;
    if (s >= (double)(t->n - 1)) {
        rk_atmosphere(&m->k, z, rho, a);
        *rho *= t->ratio;
        return;
    }
    if (s > 0.0) { i = (int)s; f = s - (double)i; } else { i = 0; f = 0.0; }
    *rho = t->rho[i] + (t->rho[i + 1] - t->rho[i]) * f;
    *a = t->a[i] + (t->a[i + 1] - t->a[i]) * f;
}

/* The air along one prediction's layers: rho kg/m^3, a m/s and g m/s^2 at each layer's start
 * (2 i) and middle (2 i + 1), filled on first use; the layers' altitudes are the same sums in every
 * prediction from one state, so a level solve computes the air once (the numbers unchanged) */
#define AIR_SLOTS 1024
typedef struct {
    unsigned char set[AIR_SLOTS];
    double rho[AIR_SLOTS], a[AIR_SLOTS], g[AIR_SLOTS];
} AirCache;

static void air_g(const RkBrakePredictor *p, double h, double *rho, double *a, double *g, AirCache *c, int slot)
{
    const RkModel *m = p->m;
    if (c && slot < AIR_SLOTS && c->set[slot]) {
        *rho = c->rho[slot]; *a = c->a[slot]; *g = c->g[slot];
        return;
    }
    air(m, h, rho, a);
    if (m->const_g) *g = m->k.G0;
    else {
        double r = m->k.RE / (m->k.RE + m->site_m + h);
        *g = m->k.G0 * r * r;
    }
    if (c && slot < AIR_SLOTS) {
        c->rho[slot] = *rho; c->a[slot] = *a; c->g[slot] = *g;
        c->set[slot] = 1;
    }
}

/* ApogeeController._k_g: k = 0.5 rho (drag area) kg/m and g m/s^2 at h with vertical speed^2 v2 */
static void k_g(const RkBrakePredictor *p, double h, double v2, double level, double *k, double *g, AirCache *ac,
                int slot)
{
    const RkModel *m = p->m;
    const RkDragTable *d = p->drag;
    double rho, a, mach, cd, cda;
    air_g(p, h, &rho, &a, g, ac, slot);
    mach = v2 > 0.0 ? sqrt(v2) / a : 0.0;
    if (d->nz > 0) cd = rk_cd_table(d->mach, d->nm, d->cd, d->alt, d->nz, mach, h);
    else if (mach <= d->mach[0]) cd = d->cd[0];
    else if (mach >= d->mach[d->nm - 1]) cd = d->cd[d->nm - 1];
    else {
        int i = rk_bisect_right(d->mach, d->nm, mach);
        double m0 = d->mach[i - 1];
        cd = d->cd[i - 1] + (d->cd[i] - d->cd[i - 1]) * (mach - m0) / (d->mach[i] - m0);
    }
    cda = cd * p->cd_scale * p->area;
    if (level > 0.0) {
        double cdb = rk_cd_table(m->brake_mach, m->brake_nm, m->brake_cd, m->brake_levels, m->brake_nl, mach, level)
                     * m->brake_area;
        cda = m->brake_override ? cdb : cda + cdb;
    }
    *k = 0.5 * rho * cda;
}

static double predict(const RkBrakePredictor *p, double h, double v, double level, AirCache *ac)
{
    double v2 = v * v, mass = p->mass, dh = p->layer_m, k, g, c, gain;
    int i = 0;
    if (!(v > 0.0)) return h;
    for (;; i++) {
        k_g(p, h, v2, level, &k, &g, ac, 2 * i);
        if (k > 0.0) {
            double v2_mid;
            c = mass * g / k; /* the terminal speed squared, m^2/s^2 */
            v2_mid = (v2 + c) * exp(-k * dh / mass) - c;
            if (v2_mid > 0.0) k_g(p, h + 0.5 * dh, v2_mid, level, &k, &g, ac, 2 * i + 1);
        }
        if (!(k > 0.0)) {
            gain = v2 / (2.0 * g);
            if (gain <= dh) return h + gain;
            v2 -= 2.0 * g * dh;
        } else {
            c = mass * g / k;
            gain = mass / (2.0 * k) * log1p(v2 / c);
            if (gain <= dh) return h + gain;
            v2 = (v2 + c) * exp(-2.0 * k * dh / mass) - c;
        }
        h += dh;
    }
}

double rk_brake_predict(const RkBrakePredictor *p, double h, double v, double level)
{
    return predict(p, h, v, level, NULL);
}

double rk_brake_level_for(const RkBrakePredictor *p, double h, double v, double target, double guess,
                          double level_tol, double apogee_tol, int max_iter, double *apogee_closed, int *evals)
{
    double f0, f1, fg, a, b, fa, fb, x = 0.5, fx;
    int side = 0, it, n = 0;
    AirCache ac;
    memset(ac.set, 0, sizeof ac.set);
    *apogee_closed = predict(p, h, v, 0.0, &ac);
    n++;
    f0 = *apogee_closed - target;
    if (f0 <= 0.0) { *evals = n; return 0.0; }
    if (guess > 0.0 && guess < 1.0) {
        /* the last sample's level first: below it the bracket [0, guess] needs no prediction at 1 */
        fg = predict(p, h, v, guess, &ac) - target;
        n++;
        if (fabs(fg) < apogee_tol) { *evals = n; return guess; }
        if (fg < 0.0) { a = 0.0; fa = f0; b = guess; fb = fg; goto solve; }
        a = guess; fa = fg;
    } else {
        a = 0.0; fa = f0;
    }
    f1 = predict(p, h, v, 1.0, &ac) - target;
    n++;
    if (f1 >= 0.0) { *evals = n; return 1.0; }
    b = 1.0; fb = f1;
solve:
    for (it = 0; it < max_iter; it++) {
        x = (a * fb - b * fa) / (fb - fa);
        fx = predict(p, h, v, x, &ac) - target;
        n++;
        if (fx > 0.0) {
            a = x; fa = fx;
            if (side == -1) fb *= 0.5;
            side = -1;
        } else {
            b = x; fb = fx;
            if (side == 1) fa *= 0.5;
            side = 1;
        }
        if (b - a < level_tol || fabs(fx) < apogee_tol) break;
    }
    *evals = n;
    return x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x);
}

/* ---- the sampled controller ---- */

double rk_noise_gauss(unsigned long long *state)
{
    unsigned long long z;
    double u1, u2;
    z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    u1 = ((double)(z >> 11) + 0.5) * 0x1.0p-53;
    z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    u2 = ((double)(z >> 11) + 0.5) * 0x1.0p-53;
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

int rk_brake_ring_size(double delay_s, double rate_hz)
{
    double n = ceil(delay_s * rate_hz) + 4.0;
    return n > 1.0e6 ? 1000000 : (int)n;
}

double rk_brake_instant(const RkBrakeCtl *c, long long k)
{
    return (double)k / c->rate;
}

int rk_brake_due(const RkBrakeCtl *c, double t)
{
    return !c->retracted && t >= rk_brake_instant(c, c->k) - c->tol;
}

/* AirbrakeSettings.level_at: linear between the schedule's points, held past its ends */
static double schedule_level(const RkBrakeCtl *c, double t)
{
    int i;
    if (c->nsch < 1) return 0.0;
    if (t <= c->sch_t[0]) return c->sch_l[0];
    if (t >= c->sch_t[c->nsch - 1]) return c->sch_l[c->nsch - 1];
    i = rk_bisect_right(c->sch_t, c->nsch, t);
    return c->sch_l[i - 1] + (c->sch_l[i] - c->sch_l[i - 1]) * (t - c->sch_t[i - 1]) / (c->sch_t[i] - c->sch_t[i - 1]);
}

/* ApogeeController.observe */
static void observe(RkBrakeCtl *c, double t, double h, double v)
{
    double hh = h, vv = v;
    if (c->noise > 0.0) {
        hh = h + c->noise * rk_noise_gauss(&c->rng);
        vv = c->has_last_alt ? (hh - c->last_alt) / c->period : 0.0;
        c->last_alt = hh;
        c->has_last_alt = 1;
    }
    /* several instants sampled at one t (a step longer than the period): the last reading taken at
     * t stands for them, as flight/airbrakes.py's reading() picks the last of equal times, so the
     * ring holds one reading per distinct time (and enough of them for the delay) */
    if (!(c->n > 0 && c->rt[c->head] == t)) {
        c->head = (c->head + 1) % c->cap;
        if (c->n < c->cap) c->n++;
    }
    c->rt[c->head] = t; c->rh[c->head] = hh; c->rv[c->head] = vv;
}

/* ApogeeController.reading: the latest reading at least delay old; -1 when none */
static int reading(const RkBrakeCtl *c, double t)
{
    int i, j;
    double cut = t - c->delay + c->tol;
    if (c->n == 0) return -1;
    if (!(c->delay > 0.0)) return c->head;
    for (i = 0; i < c->n; i++) {
        j = (c->head - i + c->cap) % c->cap;
        if (c->rt[j] <= cut) return j;
    }
    return -1;
}

/* ApogeeController.demand */
static double apogee_demand(RkBrakeCtl *c, double tk, double t, RkBrakeSample *out)
{
    int j;
    double h, v, level, closed;
    int n;
    if (tk < c->burnout - c->tol) return 0.0;
    j = reading(c, t);
    if (j < 0 || c->rt[j] < c->burnout - c->tol) return 0.0;
    h = c->rh[j]; v = c->rv[j];
    if (!c->reach_set) {
        c->reach_lo = rk_brake_predict(c->pred, h, v, 1.0);
        c->reach_hi = rk_brake_predict(c->pred, h, v, 0.0);
        c->reach_t = t;
        c->reach_set = 1;
    }
    level = rk_brake_level_for(c->pred, h, v, c->target, c->last_demand, c->level_tol, c->apogee_tol, c->max_iter,
                               &closed, &n);
    c->last_demand = level;
    out->predicted = 1; out->h = h; out->v = v; out->demand = level; out->closed = closed;
    return level;
}

void rk_brake_instant_sample(RkBrakeCtl *c, double t, double h, double v, RkBrakeSample *out)
{
    double tk = rk_brake_instant(c, c->k), target, d, nw;
    out->predicted = 0;
    if (c->kind == RK_BRAKE_APOGEE) observe(c, t, h, v);
    if (c->deploy_after_burnout && tk < c->burnout - c->tol) target = 0.0;
    else if (c->kind == RK_BRAKE_APOGEE) target = apogee_demand(c, tk, t, out);
    else target = schedule_level(c, tk);
    /* the actuator's rate: at most step from the previous sample's level */
    d = target - c->level;
    if (d > c->step) d = c->step;
    if (d < -c->step) d = -c->step;
    nw = c->level + d;
    nw = nw < 0.0 ? 0.0 : (nw > 1.0 ? 1.0 : nw);
    c->level = nw;
    out->t = t;
    out->level = nw;
    c->k++;
}

int rk_brake_apogee(RkBrakeCtl *c, double t, double v, int apogee_event, RkBrakeSample *out)
{
    int apogee;
    if (c->retracted) return 0;
    apogee = apogee_event || (c->vy_seen > 0.0 && v < 0.0);
    if (v > c->vy_seen) c->vy_seen = v;
    if (!apogee) return 0;
    c->retracted = 1;
    c->level = 0.0;
    out->t = t; out->level = 0.0; out->predicted = 0;
    return 1;
}
