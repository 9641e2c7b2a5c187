/* The flight stepper in plain C99: see rkflight.h.  Each function names the Python it follows. */
#include <math.h>
#include <string.h>
#include "rkflight.h"
#include "rkrecovery.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

const char *const rk_event_names[RK_EV_COUNT] = {
    "ignition", "liftoff", "rail_exit", "hold_end", "burnout", "separation", "apogee", "landing", "no_liftoff",
    "altitude_trigger", "drogue", "main"};

/* math.radians / math.degrees: x * (pi / 180), x * (180 / pi) as CPython computes them */
static double radians(double x) { return x * (M_PI / 180.0); }
static double degrees(double x) { return x * (180.0 / M_PI); }

double rk_deflected_angle_deg(double angle_deg, double mass_kg, double rod_m, double radius_m, double modulus_pa,
                              double g0, double *delta_deg)
{
    double inertia = 0.25 * M_PI * pow(radius_m, 4.0);
    double load = cos(radians(angle_deg)) * mass_kg * g0;
    double delta = degrees(load * pow(rod_m, 2.0) / (2.0 * modulus_pa * inertia));
    double out = angle_deg - delta;
    if (delta_deg) *delta_deg = delta;
    return out < 0.0 ? NAN : out;
}

void rk_flight_setup(RkFlight *f, const RkModel *m, int frame, int method, double dt, double rtol, double atol,
                     double launch_angle_rad, double heading_rad, double rail_len, double cd_scale,
                     double thrust_scale)
{
    int i;
    f->m = m;
    f->frame = frame;
    f->method = method;
    f->ns = m->has_att ? RK_NSA : RK_NS;
    f->dt = dt;
    f->rtol = rtol;
    f->atol = atol;
    f->launch_angle_rad = launch_angle_rad;
    f->heading_rad = heading_rad;
    f->rail_len = rail_len;
    f->cd_scale = cd_scale;
    f->thrust_scale = thrust_scale;
    f->wind_along = m->wind_along;
    f->wind_east = m->wind_east;
    f->wind_north = m->wind_north;
    f->c0 = cos(launch_angle_rad);
    f->s0 = sin(launch_angle_rad);
    f->hs = sin(heading_rad);
    f->hc = cos(heading_rad);
    if (m->has_air) {
        /* core/model.py _plane_table: the winds in the launch axes */
        for (i = 0; i < m->air.n; i++) {
            double e = m->air.we[i], n = m->air.wn[i];
            f->awx[i] = e * f->hs + n * f->hc;
            f->awc[i] = e * f->hc - n * f->hs;
        }
    }
}

/* core/model.py make_params */
static void make_params(const RkFlight *f, int seg_i, int on_rail, const RkInputs *in, RkParams *p)
{
    const RkModel *m = f->m;
    const RkSegment *sg = &m->seg[seg_i];
    const RkDragTable *d = &m->drag[sg->drag];
    double along = in->wind + f->wind_along, cross = 0.0;
    double east = in->east + f->wind_east, north = in->north + f->wind_north;
    if (east != 0.0 || north != 0.0) {
        double sa = sin(f->heading_rad), ca = cos(f->heading_rad);
        double a = east * sa + north * ca, c = east * ca - north * sa;
        along = along + a;
        cross = c;
    }
    p->k = &m->k;
    p->ns = f->ns;
    /* Params.att: the axis turns off the rail with no parachute open */
    p->has_att = m->has_att && !on_rail && !(in->cda != 0.0);
    p->att_n = m->att_n;
    p->att_mach = m->att_mach; p->att_s0 = m->att_s0; p->att_s1 = m->att_s1; p->att_s2 = m->att_s2;
    p->att_aref = m->att_aref; p->att_md = m->att_md; p->att_m1d = m->att_m1d; p->att_jd = m->att_jd;
    p->att_xp = m->att_xp; p->att_kp = m->att_kp;
    p->on_rail = on_rail;
    p->nm = sg->nm;
    p->mt = sg->mt;
    p->mf = sg->mf;
    p->t_ig = sg->t_ig;
    p->thrust_scale = f->thrust_scale;
    p->ppi = sg->ppi;
    p->nd = d->nm;
    p->dm = d->mach;
    p->dc = d->cd;
    p->nz = d->nz;
    p->dz = d->alt;
    p->cd_scale = f->cd_scale;
    p->area = sg->area;
    p->cda = in->cda;
    p->wind = along;
    p->site = m->site_m;
    p->c0 = f->c0;
    p->s0 = f->s0;
    p->const_g = m->const_g;
    p->drag_on = m->drag_on;
    p->windc = cross;
    p->thrust_air = m->thrust_air;
    /* core.model.AirbrakeDrag.params: the brakes act when open (level > 0; NaN is closed) */
    if (m->has_brake && in->brake > 0.0) {
        p->has_brake = 1;
        p->nbl = m->brake_nl;
        p->nbm = m->brake_nm;
        p->brake_override = m->brake_override;
        p->bl = m->brake_levels;
        p->bm = m->brake_mach;
        p->bc = m->brake_cd;
        p->brake_area = m->brake_area;
        p->brake_level = in->brake;
    } else {
        p->has_brake = 0;
        p->nbl = p->nbm = p->brake_override = 0;
        p->bl = p->bm = p->bc = NULL;
        p->brake_area = p->brake_level = 0.0;
    }
    if (m->has_air) {
        p->na = m->air.n;
        p->az0 = m->air.z0;
        p->ainv = 1.0 / m->air.dz;
        p->alast = (double)(m->air.n - 1);
        p->aratio = m->air.ratio;
        p->arho = m->air.rho;
        p->aa = m->air.a;
        p->awx = f->awx;
        p->awc = f->awc;
    } else {
        p->na = 0;
        p->az0 = p->ainv = p->alast = p->aratio = 0.0;
        p->arho = p->aa = p->awx = p->awc = NULL;
    }
}

static int same_inputs(const RkInputs *a, const RkInputs *b)
{
    return a->wind == b->wind && a->cda == b->cda && a->east == b->east && a->north == b->north
           && (a->brake == b->brake || (!(a->brake > 0.0) && !(b->brake > 0.0)));
}

/* core/model.py kinematics: (vx, vy, vc, x, altitude, c, mass) */
static void kinematics(int frame, const double *y, double *o)
{
    if (frame == 0) {
        o[0] = y[0]; o[1] = y[1]; o[2] = y[5]; o[3] = y[2]; o[4] = y[3]; o[5] = y[6]; o[6] = y[4];
    } else {
        double vh = y[0] * cos(y[1]);
        o[0] = vh * cos(y[5]); o[1] = y[0] * sin(y[1]); o[2] = vh * sin(y[5]);
        o[3] = y[2]; o[4] = y[3]; o[5] = y[6]; o[6] = y[4];
    }
}

/* FlightStepper._event */
static void make_event(const RkFlight *f, int kind, const RkState *st, RkEvent *e)
{
    double k[7];
    kinematics(f->frame, st->y, k);
    e->kind = kind;
    e->t = st->t;
    e->stage = f->m->seg[st->segment].stage;
    e->x = k[3]; e->h = k[4]; e->vx = k[0]; e->vy = k[1]; e->m = k[6]; e->c = k[5]; e->vc = k[2];
    /* core/model.py east_north_from_plane */
    {
        double sa = sin(f->heading_rad), ca = cos(f->heading_rad);
        e->east = k[3] * sa + k[5] * ca;
        e->north = k[3] * ca - k[5] * sa;
    }
}

double rk_event_speed(const RkEvent *e)
{
    return sqrt(pow(e->vx, 2.0) + pow(e->vy, 2.0) + pow(e->vc, 2.0));
}

static void add_event(RkEvent *ev, int cap, int *nev, const RkEvent *e)
{
    if (*nev < cap) ev[*nev] = *e;
    (*nev)++;
}

static void push(const RkFlight *f, int kind, const RkState *st, RkEvent *ev, int cap, int *nev)
{
    RkEvent e;
    make_event(f, kind, st, &e);
    add_event(ev, cap, nev, &e);
}

/* FlightStepper._refresh: the state's cached derivative and forces under fresh params */
static void refresh(const RkFlight *f, RkState *st, const RkInputs *in)
{
    RkParams p;
    make_params(f, st->segment, st->on_rail, in, &p);
    rk_deriv(&p, f->frame, st->t, st->y, st->k1, st->fr);
    st->cached = 1;
    st->cache_in = *in;
}

int rk_start(const RkFlight *f, RkState *st, RkEvent *ev)
{
    const RkModel *m = f->m;
    int i, n = 0;
    memset(st, 0, sizeof(*st));
    st->on_rail = 1;
    st->lifted_off = 1;
    /* core/model.py from_xy at rest: xy zeros; pp theta = the launch angle (the hint), psi 0 */
    st->y[4] = m->seg[0].mass_start;
    if (f->frame == 1) st->y[1] = f->launch_angle_rad;
    if (f->ns == RK_NSA) { st->y[7] = f->c0; st->y[8] = f->s0; } /* the axis along the rail, not turning */
    for (i = 0; i < m->seg[0].nstart; i++) {
        if (ev) make_event(f, m->seg[0].start_events[i], st, &ev[n]);
        n++;
    }
    return n;
}

/* FlightStepper._transition */
static void transition(const RkFlight *f, RkState *st, const RkInputs *in, RkEvent *ev, int cap, int *nev)
{
    const RkModel *m = f->m;
    const RkSegment *nxt = &m->seg[st->segment + 1];
    int was_burn = m->seg[st->segment].kind == RK_SEG_BURN, i;
    st->y[4] = nxt->mass_start;
    st->segment += 1;
    refresh(f, st, in);
    for (i = 0; i < nxt->nstart; i++) push(f, nxt->start_events[i], st, ev, cap, nev);
    if (st->on_rail && !st->moved && was_burn) {
        st->landed = 1;
        st->lifted_off = 0;
        push(f, RK_EV_NO_LIFTOFF, st, ev, cap, nev);
    }
}

/* FlightStepper._initial_step */
static double initial_step(const RkFlight *f, const double *y, const double *k1)
{
    double s0 = 0.0, s1 = 0.0, d0, d1, h0;
    int j;
    for (j = 0; j < f->ns; j++) s0 += pow(y[j] / (f->atol + f->rtol * fabs(y[j])), 2.0);
    for (j = 0; j < f->ns; j++) s1 += pow(k1[j] / (f->atol + f->rtol * fabs(y[j])), 2.0);
    d0 = sqrt(s0 / 5.0);
    d1 = sqrt(s1 / 5.0);
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    if (h0 < 1e-6) h0 = 1e-6;
    return h0 < 1.0 ? h0 : 1.0;
}

/* FlightStepper._adaptive_step with the kernel's step (error norm and forces at y_new) */
static int adaptive_step(const RkFlight *f, const RkParams *p, double t, const double *y, const double *k1,
                         double t_cap, double h, double *h_out, double *yn, double *h_next, double *k_new,
                         double *fr_new)
{
    const RkTableau *tb = &f->m->k.tab[f->method];
    double k[RK_MAXS + 1][RK_NSA], err[RK_NSA];
    int j, ns = f->ns;
    if (h == 0.0) h = initial_step(f, y, k1);
    if (f->dt > 0.0 && h > f->dt) h = f->dt;
    for (;;) {
        int clipped = t + h >= t_cap;
        double h_try = clipped ? t_cap - t : h, norm, q;
        for (j = 0; j < ns; j++) k[0][j] = k1[j];
        rk_step(p, tb, f->frame, t, y, h_try, k, yn, fr_new, err);
        norm = rk_error_norm(f->frame, ns, y, yn, err, f->rtol, f->atol);
        if (norm <= 1.0) {
            double factor = 10.0, grown, keep = clipped ? h : 0.0;
            if (norm != 0.0) { q = 0.9 * pow(norm, -0.2); factor = q < 10.0 ? q : 10.0; }
            grown = h_try * factor;
            *h_next = keep > grown ? keep : grown;
            *h_out = h_try;
            for (j = 0; j < ns; j++) k_new[j] = k[tb->s][j];
            return 0;
        }
        q = 0.9 * pow(norm, -0.2);
        h = h_try * (q > 0.2 ? q : 0.2);
        if (h < 1e-12 * (fabs(t) > 1.0 ? fabs(t) : 1.0)) return -1;
    }
}

static double g_value(const RkFlight *f, const RkParams *p, int kind, double watch, double t, const double *y)
{
    RkEventSpec ev;
    ev.kind = kind; ev.frame = f->frame; ev.rail_len = f->rail_len; ev.ls = f->m->structure_length_m;
    ev.watch = watch;
    return rk_g_event(p, &ev, t, y);
}

/* FlightStepper._locate through the kernel: the step length, the state in yb */
static double locate(const RkFlight *f, const RkParams *p, int kind, double watch, double t, const double *y,
                     double h, const double *k1, double g0, double g1, const double *yn, const double *kn,
                     double *yb)
{
    RkEventSpec ev;
    ev.kind = kind; ev.frame = f->frame; ev.rail_len = f->rail_len; ev.ls = f->m->structure_length_m;
    ev.watch = watch;
    return rk_locate(p, &f->m->k.tab[f->method], &ev, f->frame, t, y, h, k1, g0, g1, yn, kn, yb);
}

/* FlightStepper.step: one internal step (or one stage transition) from st, never past t_limit */
static int step(const RkFlight *f, RkState *st, double t_limit, const RkInputs *in, double watch, RkEvent *ev,
                int cap, int *nev, int *triggered)
{
    const RkModel *m = f->m;
    const RkSegment *sg;
    const RkTableau *tb = &m->k.tab[f->method];
    RkParams p;
    double t, y[RK_NSA], k1[RK_NSA], fr[RK_NF], yn[RK_NSA] = {0}, k_new[RK_NSA] = {0}, fr_new[RK_NF] = {0};
    double t_cap, h, h_next, t_new, alt;
    int j, fired = -1, liftoff_now = 0, moved, adaptive = tb->has_e && tb->fsal;
    double fired_h = 0.0, fired_y[RK_NSA] = {0};
    RkState nw;
    int hint = st->hint;
    st->hint = 0;
    if (st->landed) return 0;
    sg = &m->seg[st->segment];
    t = st->t;
    if (t >= sg->t_end) {
        transition(f, st, in, ev, cap, nev);
        return 0;
    }
    make_params(f, st->segment, st->on_rail, in, &p);
    memcpy(y, st->y, sizeof y);
    if (!st->cached || !same_inputs(&st->cache_in, in)) {
        rk_deriv(&p, f->frame, t, y, k1, fr);
        hint = 0; /* the plain steps flew other inputs */
    } else {
        memcpy(k1, st->k1, sizeof k1);
        memcpy(fr, st->fr, sizeof fr);
    }
    if (f->frame == 1 && !st->on_rail && fr[7] != 0.0) {
        double vh = y[0] * cos(y[1]), VH = m->k.V_HOLD;
        if (-VH < vh && vh < VH && (y[0] > VH || y[0] < -VH)) {
            /* FlightStepper._align_heading: point the heading along the horizontal acceleration */
            double ax = fr[0], ac = fr[7], cp = cos(y[5]), sp = sin(y[5]), fr_tmp[RK_NF];
            if (ac * cp - ax * sp != 0.0) y[5] = atan2(ac, ax);
            rk_deriv(&p, f->frame, t, y, k1, fr_tmp);
            hint = 0; /* another state than the plain steps tried */
        }
    }
    t_cap = sg->t_end < t_limit ? sg->t_end : t_limit;
    if (sg->nk) {
        int i = rk_bisect_right(sg->knots, sg->nk, t + 1e-12 * (t > 1.0 ? t : 1.0));
        if (i < sg->nk && sg->knots[i] < t_cap) t_cap = sg->knots[i];
    }
    h_next = st->h_next;
    if (adaptive) {
        double hn;
        if (hint && st->hint_from == h_next && st->hint_cap == t_cap) {
            /* the plain steps accepted a try of this step (from the same h_next, up to the same
             * t_cap): adaptive_step's result, without trying again */
            h = st->hint_hacc; hn = st->hint_hn;
            memcpy(yn, st->hint_y, sizeof yn);
            memcpy(k_new, st->hint_k, sizeof k_new);
            memcpy(fr_new, st->hint_fr, sizeof fr_new);
        } else if (adaptive_step(f, &p, t, y, k1, t_cap, h_next, &h, yn, &hn, k_new, fr_new) < 0) {
            return -1;
        }
        h_next = hn;
        t_new = t + h;
    } else {
        double kk[RK_MAXS + 1][RK_NSA], err[RK_NSA], frx[RK_NF];
        double dt = f->dt, t_grid = (double)((long long)(t / dt + 1e-7) + 1) * dt;
        if (t_grid - t < 1e-9 * dt) t_grid += dt;
        h = (t_grid < t_cap ? t_grid : t_cap) - t;
        for (j = 0; j < f->ns; j++) kk[0][j] = k1[j];
        rk_step(&p, tb, f->frame, t, y, h, kk, yn, frx, err);
        t_new = t + h;
        rk_deriv(&p, f->frame, t_new, yn, k_new, fr_new);
    }
    /* state events inside (t, t + h]; the earliest ends the step there (k[3] is dz/dt in both frames) */
    moved = st->moved;
    if (st->on_rail && !moved) {
        if (k_new[2] * f->c0 + k_new[3] * f->s0 <= 0.0) {
            /* still held on the pad (thrust below weight): only propellant changes */
            double m_new = yn[4];
            memcpy(yn, y, sizeof yn);
            yn[4] = m_new;
            rk_deriv(&p, f->frame, t_new, yn, k_new, fr_new);
        } else {
            double g0 = g_value(f, &p, RK_G_LIFTOFF, 0.0, t, y);
            moved = 1;
            if (g0 < 0.0) {
                double yc[RK_NSA] = {0};
                fired_h = locate(f, &p, RK_G_LIFTOFF, 0.0, t, y, h, k1, g0,
                                 g_value(f, &p, RK_G_LIFTOFF, 0.0, t_new, yn), yn, k_new, yc);
                memcpy(fired_y, y, sizeof fired_y);
                fired_y[4] = yc[4];
                fired = RK_EV_LIFTOFF;
            } else {
                liftoff_now = 1; /* Euler: at rest at the step start, moving at its end */
            }
        }
    } else if (st->on_rail) {
        double l0 = g_value(f, &p, RK_G_LEAVE, 0.0, t, y), l1 = g_value(f, &p, RK_G_LEAVE, 0.0, t_new, yn);
        if (l0 < 0.0 && 0.0 <= l1) {
            fired_h = locate(f, &p, RK_G_LEAVE, 0.0, t, y, h, k1, l0, l1, yn, k_new, fired_y);
            fired = RK_EV_RAIL_EXIT;
        } else {
            double g1 = g_value(f, &p, RK_G_RAIL, 0.0, t_new, yn);
            if (g1 >= 0.0) {
                double g0 = g_value(f, &p, RK_G_RAIL, 0.0, t, y);
                fired = RK_EV_HOLD_END;
                if (g0 >= 0.0) { fired_h = 0.0; memcpy(fired_y, y, sizeof fired_y); }
                else fired_h = locate(f, &p, RK_G_RAIL, 0.0, t, y, h, k1, g0, g1, yn, k_new, fired_y);
            }
        }
    } else {
        if (!st->past_apogee && k1[3] > 0.0 && k_new[3] <= 0.0) {
            fired_h = locate(f, &p, RK_G_APOGEE, 0.0, t, y, h, k1, k1[3], k_new[3], yn, k_new, fired_y);
            fired = RK_EV_APOGEE;
        }
        if (!isnan(watch) && st->past_apogee && y[3] > watch && watch >= yn[3]) {
            double yt[RK_NSA] = {0};
            double ht = locate(f, &p, RK_G_WATCH, watch, t, y, h, k1, y[3] - watch, yn[3] - watch, yn, k_new, yt);
            if (fired < 0 || ht < fired_h) { fired = RK_EV_ALTITUDE_TRIGGER; fired_h = ht; memcpy(fired_y, yt, sizeof yt); }
        }
        if (yn[3] < 0.0 && 0.0 <= y[3]) {
            double yl[RK_NSA] = {0};
            double hl = locate(f, &p, RK_G_LANDING, 0.0, t, y, h, k1, y[3], yn[3], yn, k_new, yl);
            if (fired < 0 || hl < fired_h) { fired = RK_EV_LANDING; fired_h = hl; memcpy(fired_y, yl, sizeof yl); }
        }
    }
    if (fired >= 0) {
        h = fired_h;
        memcpy(yn, fired_y, sizeof yn);
        t_new = t + h;
        rk_deriv(&p, f->frame, t_new, yn, k_new, fr_new);
    }
    if (sg->t_end - t_new < 1e-12 * (t_new > 1.0 ? t_new : 1.0)) t_new = sg->t_end; /* land on the stage event */
    alt = yn[3];
    nw = *st;
    nw.t = t_new;
    memcpy(nw.y, yn, sizeof yn);
    nw.moved = moved;
    nw.landed = 0;
    nw.lifted_off = 1;
    if (alt > st->max_alt) nw.max_alt = alt;
    nw.h_next = h_next;
    memcpy(nw.k1, k_new, sizeof k_new);
    memcpy(nw.fr, fr_new, sizeof fr_new);
    nw.cached = 1;
    nw.cache_in = *in;
    if (fired < 0) {
        *st = nw;
        if (liftoff_now) {
            /* the event at the step's start, planar components only (as the Python FlightEvent) */
            RkEvent e;
            double k[7];
            kinematics(f->frame, y, k);
            memset(&e, 0, sizeof e);
            e.kind = RK_EV_LIFTOFF; e.t = t; e.stage = sg->stage;
            e.x = k[3]; e.h = k[4]; e.vx = k[0]; e.vy = k[1]; e.m = k[6];
            add_event(ev, cap, nev, &e);
            if (f->rail_len <= 0.0) {
                e.kind = RK_EV_RAIL_EXIT;
                add_event(ev, cap, nev, &e);
            }
        }
        return 0;
    }
    if (fired == RK_EV_LIFTOFF && f->rail_len <= 0.0) {
        *st = nw;
        push(f, RK_EV_LIFTOFF, st, ev, cap, nev);
        push(f, RK_EV_RAIL_EXIT, st, ev, cap, nev);
        return 0;
    }
    if (fired == RK_EV_RAIL_EXIT) {
        if (g_value(f, &p, RK_G_RAIL, 0.0, t_new, yn) < 0.0) {
            *st = nw;
            push(f, RK_EV_RAIL_EXIT, st, ev, cap, nev); /* held on: Vcr not reached yet */
            return 0;
        }
        /* Vcr reached on the rail: the hold ends where the rail does */
        nw.on_rail = 0;
        refresh(f, &nw, in);
        *st = nw;
        push(f, RK_EV_RAIL_EXIT, st, ev, cap, nev);
        push(f, RK_EV_HOLD_END, st, ev, cap, nev);
        return 0;
    }
    if (fired == RK_EV_LIFTOFF || fired == RK_EV_ALTITUDE_TRIGGER) {
        *st = nw;
        push(f, fired, st, ev, cap, nev);
        if (fired == RK_EV_ALTITUDE_TRIGGER) *triggered = 1;
        return 0;
    }
    if (fired == RK_EV_HOLD_END) {
        nw.on_rail = 0;
        refresh(f, &nw, in);
    } else if (fired == RK_EV_APOGEE) {
        nw.past_apogee = 1;
    } else {
        nw.y[3] = 0.0; /* located to ~1e-13 s; remove the residual */
        nw.landed = 1;
        nw.past_apogee = 1;
        refresh(f, &nw, in);
    }
    *st = nw;
    push(f, fired, st, ev, cap, nev);
    return 0;
}

/* FlightStepper.run_plain (the compiled kernel's loop) */
static int run_plain(const RkFlight *f, RkState *st, double t_limit, const RkInputs *in, double watch,
                     double t_stop, RkRowStats *stats)
{
    const RkSegment *sg;
    RkParams p;
    RkRunArgs a;
    RkRunState s;
    int n;
    if (st->landed || !st->cached || !same_inputs(&st->cache_in, in)) return 0;
    sg = &f->m->seg[st->segment];
    make_params(f, st->segment, st->on_rail, in, &p);
    a.method = f->method; a.frame = f->frame; a.moved = st->moved; a.past = st->past_apogee;
    a.seg_i = st->segment; a.n_max = 1 << 30; a.nk = sg->nk; a.knots = sg->knots;
    a.seg_end = sg->t_end; a.t_limit = t_limit; a.t_stop = t_stop; a.dt = f->dt > 0.0 ? f->dt : 0.0;
    a.rtol = f->rtol; a.atol = f->atol; a.watch = watch; a.rail_len = f->rail_len;
    a.ls = f->m->structure_length_m; a.rows = NULL; a.stats = stats;
    s.t = st->t; s.max_alt = st->max_alt; s.h_next = st->h_next;
    s.hint = st->hint;
    if (s.hint) {
        s.hint_from = st->hint_from; s.hint_cap = st->hint_cap; s.hint_h = st->hint_h; s.hint_hacc = st->hint_hacc;
        s.hint_hn = st->hint_hn;
        memcpy(s.hint_y, st->hint_y, sizeof s.hint_y);
        memcpy(s.hint_k, st->hint_k, sizeof s.hint_k);
        memcpy(s.hint_fr, st->hint_fr, sizeof s.hint_fr);
    }
    memcpy(s.y, st->y, sizeof s.y);
    memcpy(s.k1, st->k1, sizeof s.k1);
    memcpy(s.fr, st->fr, sizeof s.fr);
    n = rk_run(&p, &a, &s);
    st->hint = s.hint;
    if (s.hint) {
        st->hint_from = s.hint_from; st->hint_cap = s.hint_cap; st->hint_h = s.hint_h; st->hint_hacc = s.hint_hacc;
        st->hint_hn = s.hint_hn;
        memcpy(st->hint_y, s.hint_y, sizeof st->hint_y);
        memcpy(st->hint_k, s.hint_k, sizeof st->hint_k);
        memcpy(st->hint_fr, s.hint_fr, sizeof st->hint_fr);
    }
    if (n) {
        st->t = s.t; st->max_alt = s.max_alt; st->h_next = s.h_next;
        memcpy(st->y, s.y, sizeof s.y);
        memcpy(st->k1, s.k1, sizeof s.k1);
        memcpy(st->fr, s.fr, sizeof s.fr);
        st->landed = 0;
        st->lifted_off = 1;
    }
    return n;
}

int rk_advance(const RkFlight *f, RkState *st, double t_target, const RkInputs *in, double watch, RkEvent *ev,
               int cap, int *nev)
{
    const RkModel *m = f->m;
    *nev = 0;
    while (!st->landed) {
        int triggered = 0;
        if (st->t >= t_target && st->t < m->seg[st->segment].t_end) break;
        if (run_plain(f, st, t_target, in, watch, t_target, NULL)) continue;
        if (step(f, st, t_target, in, watch, ev, cap, nev, &triggered) < 0) return -1;
        if (triggered) break;
    }
    return 0;
}

/* simulate()'s record(): one trajectory row of a state (its cached forces, else forces_at) */
static void record(const RkFlight *f, const RkState *st, const RkInputs *in, RkRowStats *stats)
{
    double fr[RK_NF];
    if (st->cached && same_inputs(&st->cache_in, in)) {
        memcpy(fr, st->fr, sizeof fr);
    } else {
        RkParams p;
        double dy[RK_NSA];
        make_params(f, st->segment, st->on_rail, in, &p);
        rk_deriv(&p, f->frame, st->t, st->y, dy, fr);
    }
    rk_row_stats(stats, f->frame, st->t, st->y, fr);
}

/* RecoveryController.next_time: the earliest pending deployment (NaN: none) */
static double next_due(const double *par, const RkRecoveryState *rs)
{
    double due = NAN;
    if (par[RK_DROGUE_CD_AREA] > 0 && rs->apogee_time_s.set && !rs->drogue_time_s.set)
        due = rs->apogee_time_s.v + par[RK_DROGUE_DELAY];
    if (par[RK_MAIN_CD_AREA] > 0 && rs->main_trigger_time_s.set && !rs->main_time_s.set) {
        double d = rs->main_trigger_time_s.v + par[RK_MAIN_DELAY];
        if (isnan(due) || d < due) due = d;
    }
    return due;
}

/* RecoveryController.watch_altitude_m (NaN: none) */
static double watch_altitude(const double *par, const RkRecoveryState *rs)
{
    if (par[RK_MAIN_CD_AREA] > 0 && rs->apogee_time_s.set && !rs->main_trigger_time_s.set)
        return par[RK_MAIN_ALTITUDE];
    return NAN;
}

static void keep_event(RkSimResult *r, const RkEvent *e)
{
    if (e->kind == RK_EV_ALTITUDE_TRIGGER) return; /* the controller's business, not recorded */
    if (e->kind == RK_EV_RAIL_EXIT) rk_row_stats_event(&r->stats, 0, e->t);
    else if (e->kind == RK_EV_APOGEE) rk_row_stats_event(&r->stats, 1, e->t);
    if (r->n_events < RK_SIM_MAX_EVENTS) r->events[r->n_events] = *e;
    r->n_events++;
}

int rk_simulate(const RkFlight *f, const double *recovery, const RkInputs *wind, double t_max, RkSimResult *r)
{
    RkState *st = &r->last;
    RkInputs in = *wind;
    RkEvent ev[64];
    int nev = 0, i, n;
    const RkModel *m = f->m;
    memset(r, 0, sizeof *r);
    rk_row_stats_init(&r->stats);
    r->stats.ns = f->ns;
    in.cda = 0.0;
    n = rk_start(f, st, ev);
    for (i = 0; i < n; i++) keep_event(r, &ev[i]);
    record(f, st, &in, &r->stats);
    if (!recovery) {
        while (!st->landed && st->t < t_max) {
            if (run_plain(f, st, t_max, &in, NAN, t_max, &r->stats)) continue;
            nev = 0;
            if (step(f, st, t_max, &in, NAN, ev, 64, &nev, &i) < 0) return -1;
            record(f, st, &in, &r->stats);
            for (i = 0; i < nev && i < 64; i++) keep_event(r, &ev[i]);
        }
        return 0;
    }
    {
        RkRecoveryState rs;
        memset(&rs, 0, sizeof rs);
        while (!st->landed && st->t < t_max) {
            double t_due = next_due(recovery, &rs), limit, watch = watch_altitude(recovery, &rs), area;
            int trig = 0, drogue_before, main_before;
            RkRecoveryState before;
            limit = (isnan(t_due) || t_due <= st->t) ? t_max : (t_max < t_due ? t_max : t_due);
            nev = 0;
            n = run_plain(f, st, limit, &in, watch, limit < t_max ? limit - RK_DUE_TOLERANCE_S : limit, &r->stats);
            if (!n) {
                if (step(f, st, limit, &in, watch, ev, 64, &nev, &trig) < 0) return -1;
                record(f, st, &in, &r->stats);
            }
            for (i = 0; i < nev && i < 64; i++) keep_event(r, &ev[i]);
            /* RecoveryController.sample: the step's events, then one sample of the state */
            before = rs;
            for (i = 0; i < nev && i < 64; i++) {
                if (ev[i].kind == RK_EV_APOGEE && !rs.apogee_time_s.set) {
                    rs.apogee_time_s.v = ev[i].t; rs.apogee_time_s.set = 1;
                    rs.vy_prev.v = 0.0; rs.vy_prev.set = 1;
                    rs.t_prev.v = ev[i].t; rs.t_prev.set = 1;
                    if (ev[i].h <= recovery[RK_MAIN_ALTITUDE]) {
                        rs.main_trigger_time_s.v = ev[i].t; rs.main_trigger_time_s.set = 1;
                    }
                } else if (ev[i].kind == RK_EV_ALTITUDE_TRIGGER && !rs.main_trigger_time_s.set) {
                    rs.main_trigger_time_s.v = ev[i].t; rs.main_trigger_time_s.set = 1;
                }
            }
            drogue_before = before.drogue_time_s.set;
            main_before = before.main_time_s.set;
            rk_recovery_update(recovery, &rs, st->t, st->y[3], st->k1[3]);
            if (rs.drogue_time_s.set && !drogue_before) {
                RkEvent e;
                make_event(f, RK_EV_DROGUE, st, &e);
                keep_event(r, &e);
                if (isnan(r->stats.open_t)) r->stats.open_t = st->t;
            }
            if (rs.main_time_s.set && !main_before) {
                RkEvent e;
                make_event(f, RK_EV_MAIN, st, &e);
                keep_event(r, &e);
                if (isnan(r->stats.open_t)) r->stats.open_t = st->t;
            }
            area = rk_recovery_cd_area(recovery, &rs);
            if (area != in.cda) in.cda = area;
        }
    }
    (void)m;
    return 0;
}

/* core.model.air_at: (temperature K, pressure Pa) at altitude h AGL */
static void air_at(const RkModel *m, double h, double *temp, double *pres)
{
    double z = m->site_m + h;
    if (!m->has_air) {
        rk_temperature_pressure(&m->k, z, temp, pres);
        return;
    }
    {
        /* AtmosphereTable.at */
        const RkAirTable *a = &m->air;
        int last = a->n - 1, i = 0;
        double s = (z - a->z0) / a->dz, fr = 0.0;
        if (s >= last) {
            rk_temperature_pressure(&m->k, z, temp, pres);
            *pres = *pres * a->ratio;
            return;
        }
        if (s > 0.0) { i = (int)s; fr = s - (double)(int)s; }
        *temp = a->temp[i] + (a->temp[i + 1] - a->temp[i]) * fr;
        *pres = a->pres[i] + (a->pres[i + 1] - a->pres[i]) * fr;
    }
}

void rk_outputs(const RkFlight *f, const RkState *st, const RkInputs *in, RkOutputs *o)
{
    const RkModel *m = f->m;
    double fr[RK_NF], k[7], ax, ay, ac, thrust, vx, vy, vc, x, h, c, sa = f->hs, ca = f->hc;
    /* FlightStepper.forces_at: the state's cache when made for these inputs */
    if (st->cached && same_inputs(&st->cache_in, in)) {
        memcpy(fr, st->fr, sizeof fr);
    } else {
        RkParams p;
        double dy[RK_NSA];
        make_params(f, st->segment, st->on_rail, in, &p);
        rk_deriv(&p, f->frame, st->t, st->y, dy, fr);
    }
    ax = fr[0]; ay = fr[1]; thrust = fr[3]; ac = fr[7];
    kinematics(f->frame, st->y, k);
    vx = k[0]; vy = k[1]; vc = k[2]; x = k[3]; h = k[4]; c = k[5];
    o->t = st->t; o->x = x; o->h = h; o->m = k[6]; o->thrust = thrust; o->cd = fr[4];
    o->stage = m->seg[st->segment].stage; o->c = c;
    o->east = x * sa + c * ca;
    o->north = x * ca - c * sa;
    air_at(m, h, &o->temperature, &o->pressure);
    if (st->landed && st->lifted_off) {
        /* on the ground: at rest */
        o->vx = o->vy = o->speed = o->angle = o->mach = o->q = o->acc = 0.0;
        o->vc = o->v_east = o->v_north = o->v_up = o->specific_force = 0.0;
        o->phase = RK_PHASE_LANDED;
        return;
    }
    {
        double speed = sqrt(vx * vx + vy * vy + vc * vc), g, fy;
        if (speed > 0.0) o->angle = vc != 0.0 ? atan2(vy, hypot(vx, vc)) : atan2(vy, vx);
        else o->angle = f->launch_angle_rad;
        /* core.model.gravity_m_s2 */
        if (m->const_g) {
            g = m->k.G0;
        } else {
            double r = m->k.RE / (m->k.RE + m->site_m + h);
            g = m->k.G0 * r * r;
        }
        /* core.model.axial_specific_force */
        fy = ay + g;
        if (st->on_rail || speed <= 0.0) {
            o->specific_force = ax * f->c0 + fy * f->s0;
        } else {
            double along = (ax * vx + fy * vy + ac * vc) / speed;
            o->specific_force = st->past_apogee ? -along : along;
        }
        o->vx = vx; o->vy = vy; o->speed = speed; o->mach = fr[5]; o->q = fr[6];
        o->acc = sqrt(ax * ax + ay * ay + ac * ac);
        o->vc = vc;
        o->v_east = vx * sa + vc * ca;
        o->v_north = vx * ca - vc * sa;
        o->v_up = vy;
        /* FlightStepper.phase */
        if (st->landed) o->phase = st->lifted_off ? RK_PHASE_LANDED : RK_PHASE_PAD;
        else if (st->on_rail) o->phase = st->moved ? RK_PHASE_RAIL : RK_PHASE_PAD;
        else if (st->past_apogee) o->phase = RK_PHASE_DESCENT;
        else o->phase = thrust > 0.0 ? RK_PHASE_POWERED : RK_PHASE_COAST;
    }
}

/* ---- Model Exchange's access to the stepper's pieces (rkflight.h) ---- */
void rk_flight_params(const RkFlight *f, int seg_i, int on_rail, const RkInputs *in, RkParams *p)
{
    make_params(f, seg_i, on_rail, in, p);
}

void rk_next_segment(const RkFlight *f, RkState *st, const RkInputs *in, RkEvent *ev, int cap, int *nev)
{
    transition(f, st, in, ev, cap, nev);
}

void rk_state_event(const RkFlight *f, int kind, const RkState *st, RkEvent *e)
{
    make_event(f, kind, st, e);
}
