/*
 * RocketFMU's model callbacks (model.h) over the C stepper (core/native/rkflight.c): the native twin
 * of rocketfmu.fmu.slaves.RocketModel and the pythonfmu entry script fmu_build/rocketfmu_rocket.py,
 * with the same parameters (the subset of fmu.variables.NATIVE_ROCKET_PARAMETERS), inputs, outputs,
 * messages and doStep semantics, so a host gets the library's numbers.  No physics here, but for
 * the point mass' axis outputs (core.model.path_angle_of_attack, axis_angles: geometry of the
 * kernel's numbers).  A rocket with attitude (blob v2's attitude block, RkModel.has_att) flies its
 * axis as the library does: 13 state components (rkflight.c).
 *
 * Resources (rocketfmu-native.txt): presets=<name>,<name>... (each flown from rocket/<name>.rkd),
 * default_preset=<name>, packed=0|1 (1: an FMU of one rocket file; a preset other than its name is
 * refused, as the Python FMU does).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <ctype.h>

#include "model.h"
#include "resources.h"
#include "rocket_data.h"
#include "rkflight.h"
#include "rocket_vars.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

const char *const model_interface = MODEL_INTERFACE;

#define MAX_PRESETS 64
#define NAME_LEN 128
#define USE_ROCKET (-1.0)

/* RocketParameters of the native FMU (SI, angles in deg; -1 = the rocket file's) */
typedef struct {
    char preset[NAME_LEN];
    int frame, method, deflection;
    double dt, rtol, launch_angle, rail_length, heading, thrust_scale, cd_scale;
} Params;

/* Everything a host's get/set FMU state saves: plain bytes */
typedef struct {
    Params par;
    RkState st;
    RkInputs in;      /* the inputs in force (those of the last doStep) */
    RkInputs set_in;  /* the inputs as last set */
    double start_time, apogee_time, landing_time, landing_speed;
    int initialized;
    /* Model Exchange: me = 1 in an ME instance (inputs act at once); rail_exited: the rail exit
     * event has happened (on_rail stays 1 until the hold ends, as in the stepper) */
    int me, rail_exited;
} State;

typedef struct {
    const RkLogger *lg;
    char *resources;
    RkRes *res;
    int npresets, packed;
    char presets[MAX_PRESETS][NAME_LEN];
    char default_preset[NAME_LEN];
    char alias[NAME_LEN];
    Params start;
    State s;
    RkRocketData *data;
    char data_preset[NAME_LEN];
    RkFlight f;
    double *aw;
    RkOutputs out;
    double aoa, pitch, yaw; /* the axis' outputs, rad (core.stepper.Outputs) */
    int out_valid;            /* OUT_RK: out is the state's; OUT_AXIS: aoa, pitch, yaw are; 0: neither */
} Rocket;

#define OUT_RK 1
#define OUT_AXIS 2

#define ERR(r, ...) rk_logf((r)->lg, RK_ERROR, "logStatusError", __VA_ARGS__)

static int casefold_eq(const char *a, const char *b)
{
    while (*a && *b) {
        if (tolower((unsigned char)*a) != tolower((unsigned char)*b)) return 0;
        a++; b++;
    }
    return *a == *b;
}

/* the preset's embedded name, by Python's str(preset).strip().casefold() match; NULL if none */
static const char *find_preset(const Rocket *r, const char *value)
{
    char buf[NAME_LEN];
    size_t n;
    int i;
    while (*value && isspace((unsigned char)*value)) value++;
    n = strlen(value);
    while (n && isspace((unsigned char)value[n - 1])) n--;
    if (n >= sizeof buf) return NULL;
    memcpy(buf, value, n);
    buf[n] = 0;
    for (i = 0; i < r->npresets; i++) if (casefold_eq(buf, r->presets[i])) return r->presets[i];
    /* an FMU of one rocket file also answers to that rocket's own name (the Python FMU's PACKED_NAME) */
    if (r->packed && r->alias[0] && casefold_eq(buf, r->alias)) return r->presets[0];
    return NULL;
}

static void allowed_presets(const Rocket *r, char *buf, size_t size)
{
    int i;
    size_t used = 0;
    buf[0] = 0;
    for (i = 0; i < r->npresets && used + 3 < size; i++) {
        int k = snprintf(buf + used, size - used, "%s%s", i ? ", " : "", r->presets[i]);
        if (k < 0) break;
        used += (size_t)k;
    }
}

/* an integer start value of the resources file (decimal) */
static int start_int(const Rocket *r, const char *key, int *out)
{
    const char *v = rk_res_get(r->res, key);
    char *end;
    long x;
    if (!v) {
        rk_logf(r->lg, RK_ERROR, "logStatusError", "%s/%s: no %s= line", r->resources, RK_RESOURCES_FILE, key);
        return 1;
    }
    x = strtol(v, &end, 10);
    if (end == v || *end || x < -1000000 || x > 1000000) {
        rk_logf(r->lg, RK_ERROR, "logStatusError", "%s/%s: %s=%s is not an integer", r->resources,
                RK_RESOURCES_FILE, key, v);
        return 1;
    }
    *out = (int)x;
    return 0;
}

void *model_new(const char *resources, const RkLogger *lg)
{
    Rocket *r;
    const char *v;
    int i;
    RkRes *res = rk_res_load(resources, lg);
    if (!res) return NULL;
    v = rk_res_get(res, "model");
    if (!v || strcmp(v, "RocketFMU") != 0) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s/%s: model=%s, this binary is the RocketFMU model", resources,
                RK_RESOURCES_FILE, v ? v : "(none)");
        rk_res_free(res);
        return NULL;
    }
    r = calloc(1, sizeof *r);
    if (!r || !(r->resources = malloc(strlen(resources) + 1))) {
        rk_logf(lg, RK_ERROR, "logStatusError", "RocketFMU: out of memory");
        free(r);
        rk_res_free(res);
        return NULL;
    }
    strcpy(r->resources, resources);
    r->lg = lg;
    r->res = res;
    v = rk_res_get(res, "presets");
    while (v && *v && r->npresets < MAX_PRESETS) {
        const char *end = strchr(v, ',');
        size_t n = end ? (size_t)(end - v) : strlen(v);
        if (n > 0 && n < NAME_LEN) {
            memcpy(r->presets[r->npresets], v, n);
            r->presets[r->npresets++][n] = 0;
        }
        v = end ? end + 1 : NULL;
    }
    if (!r->npresets) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s/%s: no presets= line naming the embedded rockets", resources,
                RK_RESOURCES_FILE);
        model_free(r);
        return NULL;
    }
    /* every embedded rocket file is there and readable: a damaged FMU fails at instantiation */
    for (i = 0; i < r->npresets; i++) {
        char name[NAME_LEN + 16], *path;
        FILE *fp;
        snprintf(name, sizeof name, "rocket/%s.rkd", r->presets[i]);
        path = rk_path_join(resources, name);
        fp = path ? rk_fopen(path, "rb") : NULL;
        if (!fp) {
            rk_logf(lg, RK_ERROR, "logStatusError", "RocketFMU: the embedded rocket %s is missing or unreadable",
                    path ? path : name);
            free(path);
            model_free(r);
            return NULL;
        }
        fclose(fp);
        free(path);
    }
    v = rk_res_get(res, "default_preset");
    strcpy(r->default_preset, v && find_preset(r, v) ? find_preset(r, v) : r->presets[0]);
    v = rk_res_get(res, "packed");
    r->packed = v && strcmp(v, "1") == 0;
    v = rk_res_get(res, "alias");
    if (v && strlen(v) < NAME_LEN) strcpy(r->alias, v);
    /* start values: rocketfmu.fmu.slaves.RocketParameters, written into the resources with the model
     * description's (one source); one cached binary serves every build */
    strcpy(r->start.preset, r->default_preset);
    if (start_int(r, "start.frame", &r->start.frame) || start_int(r, "start.method", &r->start.method)
        || start_int(r, "start.deflection", &r->start.deflection)
        || rk_res_get_double(res, "start.dt", &r->start.dt) || rk_res_get_double(res, "start.rtol", &r->start.rtol)
        || rk_res_get_double(res, "start.launch_angle", &r->start.launch_angle)
        || rk_res_get_double(res, "start.rail_length", &r->start.rail_length)
        || rk_res_get_double(res, "start.heading", &r->start.heading)
        || rk_res_get_double(res, "start.thrust_scale", &r->start.thrust_scale)
        || rk_res_get_double(res, "start.cd_scale", &r->start.cd_scale)) {
        model_free(r);
        return NULL;
    }
    model_reset(r);
    return r;
}

void model_free(void *m)
{
    Rocket *r = m;
    if (!r) return;
    rk_data_free(r->data);
    free(r->aw);
    rk_res_free(r->res);
    free(r->resources);
    free(r);
}

int model_reset(void *m)
{
    Rocket *r = m;
    memset(&r->s, 0, sizeof r->s);
    r->s.par = r->start;
    r->s.apogee_time = r->s.landing_time = r->s.landing_speed = -1.0;
    r->out_valid = 0;
    return RK_OK;
}

int model_setup(void *m, double start_time_s)
{
    Rocket *r = m;
    r->s.start_time = start_time_s;
    return RK_OK;
}

/* The problems of one parameter value, as rocketfmu.fmu.slaves.build_rocket words them (0: none) */
static int check_real(const Rocket *r, unsigned vr, double v, char *msg, size_t n)
{
    (void)r;
    switch (vr) {
    case VR_dt:
    case VR_rtol:
        if (!(isfinite(v) && v > 0.0)) { snprintf(msg, n, "%s = %.17g must be > 0", vr == VR_dt ? "dt" : "rtol", v); return 1; }
        if (vr == VR_rtol && v >= 1.0) { snprintf(msg, n, "rtol = %.17g must be < 1", v); return 1; }
        return 0;
    case VR_thrust_scale:
    case VR_cd_scale: {
        const char *name = vr == VR_cd_scale ? "cd_scale" : "thrust_scale";
        if (!(isfinite(v) && v >= 0.0)) { snprintf(msg, n, "%s = %.17g must be a finite number >= 0", name, v); return 1; }
        if (vr == VR_cd_scale && v == 0.0) { snprintf(msg, n, "cd_scale = 0 must be > 0"); return 1; }
        return 0;
    }
    case VR_launch_angle:
        if (!(isfinite(v) && (v == USE_ROCKET || (0.0 <= v && v <= 90.0)))) {
            snprintf(msg, n, "launch_angle = %.17g deg must be between 0 and 90 (or -1: the rocket's)", v);
            return 1;
        }
        return 0;
    case VR_rail_length:
        if (!(isfinite(v) && (v == USE_ROCKET || v >= 0.0))) {
            snprintf(msg, n, "rail_length = %.17g m must be >= 0 (or -1: the rocket's)", v);
            return 1;
        }
        return 0;
    case VR_heading:
        if (!(isfinite(v) && (v == USE_ROCKET || (0.0 <= v && v <= 360.0)))) {
            snprintf(msg, n, "heading = %.17g deg must be between 0 and 360 (or -1: the rocket's)", v);
            return 1;
        }
        return 0;
    default:
        return 0;
    }
}

int model_exit_init(void *m)
{
    Rocket *r = m;
    Params *p = &r->s.par;
    const RkModel *md;
    char msg[512], err[512], name[NAME_LEN + 16], *path;
    const char *preset;
    int bad = 0;
    double angle, heading, rail;
    static const unsigned reals[] = {VR_dt, VR_rtol, VR_thrust_scale, VR_cd_scale, VR_launch_angle, VR_rail_length,
                                     VR_heading};
    const double vals[] = {p->dt, p->rtol, p->thrust_scale, p->cd_scale, p->launch_angle, p->rail_length, p->heading};
    size_t i;
    if (p->frame != 1 && p->frame != 2) { ERR(r, "RocketFMU parameters: frame = %d is not allowed: 1 = xy, 2 = pp", p->frame); bad = 1; }
    if (p->method < 1 || p->method > 3) {
        ERR(r, "RocketFMU parameters: method = %d is not allowed: 1 = euler, 2 = rk4, 3 = rk45", p->method);
        bad = 1;
    }
    for (i = 0; i < sizeof reals / sizeof reals[0]; i++) {
        if (check_real(r, reals[i], vals[i], msg, sizeof msg)) { ERR(r, "RocketFMU parameters: %s", msg); bad = 1; }
    }
    preset = find_preset(r, p->preset);
    if (!preset) {
        allowed_presets(r, msg, sizeof msg);
        ERR(r, "RocketFMU parameters: preset = '%s' is unknown; allowed: %s", p->preset, msg);
        return RK_ERROR;
    }
    if (bad) return RK_ERROR;
    if (!r->data || strcmp(r->data_preset, preset) != 0) {
        rk_data_free(r->data);
        r->data = NULL;
        free(r->aw);
        r->aw = NULL;
        snprintf(name, sizeof name, "rocket/%s.rkd", preset);
        path = rk_path_join(r->resources, name);
        r->data = path ? rk_data_load(path, err, sizeof err) : NULL;
        free(path);
        if (!r->data) { ERR(r, "RocketFMU: %s", path ? err : "out of memory"); return RK_ERROR; }
        strcpy(r->data_preset, preset);
        r->aw = calloc(2 * (size_t)(r->data->model.has_air ? r->data->model.air.n : 1), sizeof(double));
        if (!r->aw) { ERR(r, "RocketFMU: out of memory"); return RK_ERROR; }
    }
    md = &r->data->model;
    /* rocketfmu.rocket.build_model with the parameters as the Python FMU's build_rocket applies them */
    angle = p->launch_angle != USE_ROCKET ? p->launch_angle : md->angle_deg;
    rail = p->rail_length != USE_ROCKET ? p->rail_length : md->rail_length_m;
    heading = p->heading != USE_ROCKET ? p->heading : md->heading_deg;
    if (p->deflection) {
        double delta, out;
        if (!(md->rod_radius_m > 0.0)) {
            ERR(r, "RocketFMU parameters: deflection = true needs the rocket's launch-rod radius ([launch] "
                   "rod_radius_m), which rocket %s does not give", r->data->name);
            return RK_ERROR;
        }
        out = rk_deflected_angle_deg(angle, md->liftoff_mass_kg, rail, md->rod_radius_m, md->rod_modulus_pa,
                                     md->k.G0, &delta);
        if (isnan(out)) {
            ERR(r, "RocketFMU parameters: launch-rod deflection of %.3g deg makes the launch angle %.17g deg "
                   "negative (%.3g deg); use a stiffer or shorter rod or a steeper angle", delta, angle, angle - delta);
            return RK_ERROR;
        }
        angle = out;
    }
    r->f.awx = r->aw;
    r->f.awc = r->aw + (md->has_air ? md->air.n : 1);
    rk_flight_setup(&r->f, md, p->frame - 1, p->method - 1, p->dt, p->rtol, p->rtol, angle * (M_PI / 180.0),
                    fmod(heading, 360.0) * (M_PI / 180.0), rail, md->cd_scale * p->cd_scale,
                    md->thrust_scale * p->thrust_scale);
    rk_start(&r->f, &r->s.st, NULL);
    memset(&r->s.in, 0, sizeof r->s.in);
    r->s.apogee_time = r->s.landing_time = r->s.landing_speed = -1.0;
    r->s.rail_exited = 0;
    r->s.initialized = 1;
    r->out_valid = 0;
    return RK_OK;
}

/* the input airbrake_level's refusals, its value as Python's repr (as the Python RocketFMU's) */
static void refuse_level(Rocket *r, double value, int no_table)
{
    char num[32];
    rk_format_double(value, num, sizeof num);
    if (no_table)
        ERR(r, "RocketFMU: input airbrake_level = %s refused: rocket %s has no [airbrakes] table (0 only)", num,
            r->data ? r->data->name : "?");
    else
        ERR(r, "RocketFMU: input airbrake_level = %s must be between 0 (closed) and 1 (open)", num);
}

int model_do_step(void *m, double t, double h)
{
    Rocket *r = m;
    RkEvent ev[64];
    int nev = 0, i;
    const RkInputs *si = &r->s.set_in;
    if (!r->s.initialized) { ERR(r, "RocketFMU: doStep before a successful initialization"); return RK_ERROR; }
    /* RocketModel.do_step: the inputs set since the last step take effect now */
    if (si->brake > 0.0 && !r->data->model.has_brake) { /* set before initialization */
        refuse_level(r, si->brake, 1);
        return RK_DISCARD;
    }
    if (si->wind != r->s.in.wind || si->cda != r->s.in.cda || si->east != r->s.in.east || si->north != r->s.in.north
        || si->brake != r->s.in.brake) {
        r->s.in = *si;
        r->out_valid = 0;
    }
    if (r->s.st.landed) return RK_OK;
    if (rk_advance(&r->f, &r->s.st, t + h - r->s.start_time, &r->s.in, NAN, ev, 64, &nev) < 0) {
        ERR(r, "RocketFMU: rk45 step size underflow at t = %.17g s", r->s.st.t);
        r->out_valid = 0;
        return RK_ERROR;
    }
    for (i = 0; i < nev && i < 64; i++) {
        const RkEvent *e = &ev[i];
        if (e->kind == RK_EV_APOGEE) r->s.apogee_time = e->t + r->s.start_time;
        else if (e->kind == RK_EV_LANDING) {
            r->s.landing_time = e->t + r->s.start_time;
            r->s.landing_speed = rk_event_speed(e);
        }
        rk_logf(r->lg, RK_OK, "logEvents", "RocketFMU: %s at t = %.6f s, altitude %.3f m", rk_event_names[e->kind],
                e->t + r->s.start_time, e->h);
    }
    r->out_valid = 0;
    return RK_OK;
}

/* The kernel meets its own time events (the stage schedule, the thrust knots) inside a step: none
 * for the API file to end a step at. */
double model_cs_next_event_time(void *m)
{
    (void)m;
    return NAN;
}

int model_terminated(void *m)
{
    Rocket *r = m;
    return r->s.initialized && r->s.st.landed;
}

static void me_derivatives(Rocket *r, double *dx);

/* The state index (0-based) of a state_<i> value reference, -1 if none */
static int state_index(unsigned vr)
{
    if (vr >= VR_state_1 && vr <= VR_state_7) return (int)(vr - VR_state_1);
    if (vr >= VR_state_8 && vr <= VR_state_13) return RK_NS + (int)(vr - VR_state_8);
    return -1;
}

static int der_state_index(unsigned vr)
{
    if (vr >= VR_der_state_1 && vr <= VR_der_state_7) return (int)(vr - VR_der_state_1);
    if (vr >= VR_der_state_8 && vr <= VR_der_state_13) return RK_NS + (int)(vr - VR_der_state_8);
    return -1;
}

/* Python's float x % y for y > 0 (the sign of y) */
static double py_mod(double x, double y)
{
    double m = fmod(x, y);
    if (m != 0.0) {
        if ((y < 0.0) != (m < 0.0)) m += y;
    } else {
        m = copysign(0.0, y);
    }
    return m;
}

/* core.model.axis_angles: (pitch, yaw) rad of an axis in the launch axes (downrange, up, cross) */
static void axis_angles(double heading_rad, double nx, double ny, double nc, double *pitch, double *yaw)
{
    double hor = hypot(nx, nc);
    *pitch = atan2(ny, hor);
    *yaw = py_mod(hor == 0.0 ? heading_rad : heading_rad + atan2(nc, nx), 2.0 * M_PI);
}

/* The air-relative velocity downrange and cross-range (m/s) at altitude h AGL (m), as the forces
 * take it (core.model._aero, rkcore.c aero): the inputs' and the rocket's constant wind, plus the
 * day's wind interpolated in the weather table.  Its vertical component is vy. */
static void air_velocity(const RkParams *k, double vx, double vc, double h, double *vax, double *vac)
{
    double z = k->site + h;
    if (k->na) {
        double sidx = (z - k->az0) * k->ainv, fi = 0.0, w0;
        int ai;
        if (sidx >= k->alast) ai = -1;
        else if (sidx > 0.0) { ai = (int)sidx; fi = sidx - (double)ai; }
        else { ai = 0; fi = 0.0; }
        if (ai >= 0) {
            w0 = k->awx[ai];
            *vax = vx - k->wind - (w0 + (k->awx[ai + 1] - w0) * fi);
            w0 = k->awc[ai];
            *vac = vc - k->windc - (w0 + (k->awc[ai + 1] - w0) * fi);
            return;
        }
    }
    *vax = vx - k->wind;
    *vac = vc - k->windc;
}

/* core/model.py kinematics: (vx, vy, vc) m/s of a state in the flight's frame */
static void velocity_of(int frame, const double *y, double *vx, double *vy, double *vc)
{
    if (frame == 0) { *vx = y[0]; *vy = y[1]; *vc = y[5]; return; }
    {
        double vh = y[0] * cos(y[1]);
        *vx = vh * cos(y[5]);
        *vy = y[0] * sin(y[1]);
        *vc = vh * sin(y[5]);
    }
}

/* core.stepper.FlightStepper.outputs' axis: (angle of attack, pitch, yaw), rad.  With attitude the
 * state's axis and the forces' angle of attack (the state's cached forces when made for these
 * inputs, as forces_at); the point mass: core.model.path_angle_of_attack.  0 angle of attack once
 * landed. */
static void axis_outputs(Rocket *r)
{
    const RkState *st = &r->s.st;
    const RkFlight *f = &r->f;
    RkParams p;
    double vx, vy, vc, vax, vac, va, vg, nx, ny, nc, vd, d;
    if (f->ns == RK_NSA) {
        double fr[RK_NF];
        const RkInputs *in = &r->s.in, *ci = &st->cache_in;
        if (st->cached && ci->wind == in->wind && ci->cda == in->cda && ci->east == in->east
            && ci->north == in->north && ci->brake == in->brake) {
            memcpy(fr, st->fr, sizeof fr);
        } else {
            double dy[RK_NSA];
            rk_flight_params(f, st->segment, st->on_rail, in, &p);
            rk_deriv(&p, f->frame, st->t, st->y, dy, fr);
        }
        r->aoa = fr[8];
        axis_angles(f->heading_rad, st->y[7], st->y[8], st->y[9], &r->pitch, &r->yaw);
    } else {
        rk_flight_params(f, st->segment, st->on_rail, &r->s.in, &p);
        velocity_of(f->frame, st->y, &vx, &vy, &vc);
        air_velocity(&p, vx, vc, st->y[3], &vax, &vac);
        va = sqrt(vax * vax + vy * vy + vac * vac);
        vg = sqrt(vx * vx + vy * vy + vc * vc);
        if (st->on_rail || vg <= 0.0) { nx = p.c0; ny = p.s0; nc = 0.0; }
        else if (f->m->thrust_air && va > 0.0) { nx = vax / va; ny = vy / va; nc = vac / va; }
        else { nx = vx / vg; ny = vy / vg; nc = vc / vg; }
        axis_angles(f->heading_rad, nx, ny, nc, &r->pitch, &r->yaw);
        if (va <= 0.0) {
            r->aoa = 0.0;
        } else {
            vd = nx * vax + ny * vy + nc * vac;
            d = va * va - vd * vd;
            if (!(d > 0.0)) d = 0.0; /* max(0.0, d) */
            r->aoa = atan2(sqrt(d), vd);
        }
    }
    if (st->landed && st->lifted_off) r->aoa = 0.0; /* on the ground: at rest */
}

static const RkOutputs *outputs(Rocket *r)
{
    if (!(r->out_valid & OUT_RK)) {
        rk_outputs(&r->f, &r->s.st, &r->s.in, &r->out);
        r->out_valid |= OUT_RK;
    }
    return &r->out;
}

/* the axis' outputs, made when one is asked for (a host reading others pays nothing for them) */
static const Rocket *axis(Rocket *r)
{
    if (!(r->out_valid & OUT_AXIS)) {
        axis_outputs(r);
        r->out_valid |= OUT_AXIS;
    }
    return r;
}

int model_get_real(void *m, unsigned vr, double *value)
{
    Rocket *r = m;
    const Params *p = &r->s.par;
    const RkOutputs *o;
    switch (vr) {
    case VR_dt: *value = p->dt; return RK_OK;
    case VR_rtol: *value = p->rtol; return RK_OK;
    case VR_launch_angle: *value = p->launch_angle; return RK_OK;
    case VR_rail_length: *value = p->rail_length; return RK_OK;
    case VR_heading: *value = p->heading; return RK_OK;
    case VR_thrust_scale: *value = p->thrust_scale; return RK_OK;
    case VR_cd_scale: *value = p->cd_scale; return RK_OK;
    case VR_wind_speed: *value = r->s.set_in.wind; return RK_OK;
    case VR_chute_cd_area: *value = r->s.set_in.cda; return RK_OK;
    case VR_wind_east: *value = r->s.set_in.east; return RK_OK;
    case VR_wind_north: *value = r->s.set_in.north; return RK_OK;
    case VR_airbrake_level: *value = r->s.set_in.brake; return RK_OK;
    case VR_apogee_time: *value = r->s.apogee_time; return RK_OK;
    case VR_landing_time: *value = r->s.landing_time; return RK_OK;
    case VR_landing_speed: *value = r->s.landing_speed; return RK_OK;
    default: break;
    }
    {
        /* the states and their derivatives: state_1 .. state_7 (the first release's), state_8 ..
         * state_13 after the axis' outputs */
        int i = state_index(vr), der = 0;
        if (i < 0) { i = der_state_index(vr); der = 1; }
        if (i >= 0) {
            double dx[RK_NSA];
            if (!r->s.initialized) { *value = 0.0; return RK_OK; }
            if (!der) { *value = r->s.st.y[i]; return RK_OK; }
            me_derivatives(r, dx);
            *value = dx[i];
            return RK_OK;
        }
    }
    if (!r->s.initialized) {
        /* RocketOutputs() before initialization: zeros */
        switch (vr) {
        case VR_x: case VR_altitude: case VR_vx: case VR_vy: case VR_speed: case VR_flight_angle:
        case VR_acceleration: case VR_mass: case VR_thrust: case VR_cd: case VR_mach: case VR_dynamic_pressure:
        case VR_apogee: case VR_east: case VR_north: case VR_v_east: case VR_v_north: case VR_v_up:
        case VR_specific_force: case VR_pressure: case VR_temperature: case VR_angle_of_attack: case VR_pitch:
        case VR_yaw:
            *value = 0.0;
            return RK_OK;
        default:
            break;
        }
    } else {
        o = outputs(r);
        switch (vr) {
        case VR_x: *value = o->x; return RK_OK;
        case VR_altitude: *value = o->h; return RK_OK;
        case VR_vx: *value = o->vx; return RK_OK;
        case VR_vy: *value = o->vy; return RK_OK;
        case VR_speed: *value = o->speed; return RK_OK;
        case VR_flight_angle: *value = o->angle * (180.0 / M_PI); return RK_OK;
        case VR_acceleration: *value = o->acc; return RK_OK;
        case VR_mass: *value = o->m; return RK_OK;
        case VR_thrust: *value = o->thrust; return RK_OK;
        case VR_cd: *value = o->cd; return RK_OK;
        case VR_mach: *value = o->mach; return RK_OK;
        case VR_dynamic_pressure: *value = o->q; return RK_OK;
        case VR_apogee: *value = r->s.st.max_alt; return RK_OK;
        case VR_east: *value = o->east; return RK_OK;
        case VR_north: *value = o->north; return RK_OK;
        case VR_v_east: *value = o->v_east; return RK_OK;
        case VR_v_north: *value = o->v_north; return RK_OK;
        case VR_v_up: *value = o->v_up; return RK_OK;
        case VR_specific_force: *value = o->specific_force; return RK_OK;
        case VR_pressure: *value = o->pressure; return RK_OK;
        case VR_temperature: *value = o->temperature; return RK_OK;
        case VR_angle_of_attack: *value = axis(r)->aoa * (180.0 / M_PI); return RK_OK;
        case VR_pitch: *value = axis(r)->pitch * (180.0 / M_PI); return RK_OK;
        case VR_yaw: *value = axis(r)->yaw * (180.0 / M_PI); return RK_OK;
        default: break;
        }
    }
    ERR(r, "RocketFMU: value reference %u is not a Real variable", vr);
    return RK_ERROR;
}

int model_get_integer(void *m, unsigned vr, int *value)
{
    Rocket *r = m;
    switch (vr) {
    case VR_frame: *value = r->s.par.frame; return RK_OK;
    case VR_method: *value = r->s.par.method; return RK_OK;
    case VR_stage: *value = r->s.initialized ? outputs(r)->stage : 1; return RK_OK;
    case VR_phase: *value = r->s.initialized ? outputs(r)->phase : 0; return RK_OK;
    default:
        ERR(r, "RocketFMU: value reference %u is not an Integer variable", vr);
        return RK_ERROR;
    }
}

int model_get_boolean(void *m, unsigned vr, int *value)
{
    Rocket *r = m;
    switch (vr) {
    case VR_deflection: *value = r->s.par.deflection; return RK_OK;
    case VR_landed: *value = r->s.initialized && r->s.st.landed; return RK_OK;
    default:
        ERR(r, "RocketFMU: value reference %u is not a Boolean variable", vr);
        return RK_ERROR;
    }
}

int model_get_string(void *m, unsigned vr, const char **value)
{
    Rocket *r = m;
    if (vr == VR_preset) { *value = r->s.par.preset; return RK_OK; }
    ERR(r, "RocketFMU: value reference %u is not a String variable", vr);
    return RK_ERROR;
}

static int fixed(Rocket *r, const char *name, int initialized)
{
    if (!initialized) return 0;
    ERR(r, "RocketFMU: parameter %s is fixed; it can be set only before initialization (the value is ignored)", name);
    return 1;
}

int model_set_real(void *m, unsigned vr, double value, int initialized)
{
    Rocket *r = m;
    Params *p = &r->s.par;
    char msg[256];
    double *dst = NULL;
    const char *name = NULL;
    switch (vr) {
    case VR_wind_speed: case VR_chute_cd_area: case VR_wind_east: case VR_wind_north: {
        const char *iname = vr == VR_wind_speed ? "wind_speed" : vr == VR_chute_cd_area ? "chute_cd_area"
                          : vr == VR_wind_east ? "wind_east" : "wind_north";
        if (!isfinite(value) || (vr == VR_chute_cd_area && value < 0.0)) {
            ERR(r, "RocketFMU: input %s = %.17g %s refused: needs a finite number%s", iname, value,
                vr == VR_chute_cd_area ? "m2" : "m/s", vr == VR_chute_cd_area ? " >= 0" : "");
            return RK_ERROR;
        }
        if (vr == VR_wind_speed) r->s.set_in.wind = value;
        else if (vr == VR_chute_cd_area) r->s.set_in.cda = value;
        else if (vr == VR_wind_east) r->s.set_in.east = value;
        else r->s.set_in.north = value;
        if (r->s.me && r->s.initialized) { /* Model Exchange: continuous inputs act at once */
            r->s.in = r->s.set_in;
            r->out_valid = 0;
        }
        return RK_OK;
    }
    case VR_airbrake_level:
        /* the level the air brakes fly at from the next doStep on (Model Exchange: at once); a bad
         * one is refused here, as the other inputs are (FMI 2.0 allows no setReal after a step's
         * fmi2Discard, so the Python RocketFMU's refusal at doStep would end the run the same) */
        if (!(isfinite(value) && value >= 0.0 && value <= 1.0)) {
            refuse_level(r, value, 0);
            return RK_ERROR;
        }
        if (value > 0.0 && r->s.initialized && r->data && !r->data->model.has_brake) {
            refuse_level(r, value, 1);
            return RK_ERROR;
        }
        r->s.set_in.brake = value;
        if (r->s.me && r->s.initialized) {
            r->s.in = r->s.set_in;
            r->out_valid = 0;
        }
        return RK_OK;
    case VR_dt: dst = &p->dt; name = "dt"; break;
    case VR_rtol: dst = &p->rtol; name = "rtol"; break;
    case VR_launch_angle: dst = &p->launch_angle; name = "launch_angle"; break;
    case VR_rail_length: dst = &p->rail_length; name = "rail_length"; break;
    case VR_heading: dst = &p->heading; name = "heading"; break;
    case VR_thrust_scale: dst = &p->thrust_scale; name = "thrust_scale"; break;
    case VR_cd_scale: dst = &p->cd_scale; name = "cd_scale"; break;
    default:
        ERR(r, "RocketFMU: value reference %u is not a Real parameter or input (outputs cannot be set)", vr);
        return RK_ERROR;
    }
    if (fixed(r, name, initialized)) return RK_ERROR;
    if (check_real(r, vr, value, msg, sizeof msg)) {
        ERR(r, "RocketFMU: %s (not set)", msg);
        return RK_ERROR;
    }
    *dst = value;
    return RK_OK;
}

int model_set_integer(void *m, unsigned vr, int value, int initialized)
{
    Rocket *r = m;
    if (vr == VR_frame || vr == VR_method) {
        const char *name = vr == VR_frame ? "frame" : "method";
        if (fixed(r, name, initialized)) return RK_ERROR;
        if (vr == VR_frame && value != 1 && value != 2) {
            ERR(r, "RocketFMU: frame = %d is not allowed: 1 = xy, 2 = pp (not set)", value);
            return RK_ERROR;
        }
        if (vr == VR_method && (value < 1 || value > 3)) {
            ERR(r, "RocketFMU: method = %d is not allowed: 1 = euler, 2 = rk4, 3 = rk45 (not set)", value);
            return RK_ERROR;
        }
        if (vr == VR_frame) r->s.par.frame = value;
        else r->s.par.method = value;
        return RK_OK;
    }
    ERR(r, "RocketFMU: value reference %u is not an Integer parameter (outputs cannot be set)", vr);
    return RK_ERROR;
}

int model_set_boolean(void *m, unsigned vr, int value, int initialized)
{
    Rocket *r = m;
    if (vr == VR_deflection) {
        if (fixed(r, "deflection", initialized)) return RK_ERROR;
        r->s.par.deflection = value != 0;
        return RK_OK;
    }
    ERR(r, "RocketFMU: value reference %u is not a Boolean parameter (outputs cannot be set)", vr);
    return RK_ERROR;
}

int model_set_string(void *m, unsigned vr, const char *value, int initialized)
{
    Rocket *r = m;
    const char *found;
    char allowed[1024];
    if (vr != VR_preset) {
        ERR(r, "RocketFMU: value reference %u is not a String parameter", vr);
        return RK_ERROR;
    }
    if (fixed(r, "preset", initialized)) return RK_ERROR;
    if (!value) { ERR(r, "RocketFMU: preset = NULL refused: give a rocket's name"); return RK_ERROR; }
    found = find_preset(r, value);
    if (!found) {
        allowed_presets(r, allowed, sizeof allowed);
        if (r->packed) {
            ERR(r, "RocketFMU: preset = '%s' refused: this FMU embeds rocket '%s' and flies it; use the RocketFMU of "
                   "'rocketfmu fmu build --native' for the presets", value, allowed);
        } else {
            ERR(r, "RocketFMU: preset = '%s' is unknown; allowed: %s (not set)", value, allowed);
        }
        return RK_ERROR;
    }
    strcpy(r->s.par.preset, found);
    return RK_OK;
}

size_t model_state_size(void *m)
{
    (void)m;
    return sizeof(State);
}

int model_get_state(void *m, void *buffer)
{
    Rocket *r = m;
    memcpy(buffer, &r->s, sizeof r->s);
    return RK_OK;
}

static int same_params(const Params *a, const Params *b)
{
    return strncmp(a->preset, b->preset, NAME_LEN) == 0 && a->frame == b->frame && a->method == b->method
           && a->deflection == b->deflection && a->dt == b->dt && a->rtol == b->rtol
           && a->launch_angle == b->launch_angle && a->rail_length == b->rail_length && a->heading == b->heading
           && a->thrust_scale == b->thrust_scale && a->cd_scale == b->cd_scale;
}

int model_set_state(void *m, const void *buffer)
{
    Rocket *r = m;
    State s;
    memcpy(&s, buffer, sizeof s);
    if (r->s.initialized && s.initialized && !same_params(&s.par, &r->s.par)) {
        ERR(r, "RocketFMU: this FMU state was saved by an instance with other parameters (preset '%s', frame %d, "
               "method %d, dt %.17g; here '%s', %d, %d, %.17g); it is not restored", s.par.preset, s.par.frame,
            s.par.method, s.par.dt, r->s.par.preset, r->s.par.frame, r->s.par.method, r->s.par.dt);
        return RK_ERROR;
    }
    s.par.preset[NAME_LEN - 1] = 0;
    if (s.initialized && (!r->s.initialized || s.st.segment < 0 || !r->data || s.st.segment >= r->data->model.nseg)) {
        ERR(r, "RocketFMU: this FMU state is of an initialized flight; restore it into an initialized instance of "
               "the same parameters");
        return RK_ERROR;
    }
    r->s = s;
    r->out_valid = 0;
    return RK_OK;
}


/* ---- Model Exchange (model.h) ----
 * The continuous states are the stepper's state vector y (rkcore.h; frame xy: vx, vy, x, altitude,
 * mass, vcross, cross; frame pp: speed, flight-path angle, x, altitude, mass, heading angle,
 * cross; then in both frames the axis nx, ny, nc and its angular velocity wx, wy, wc rad/s), with
 * rk_deriv of the current segment's params: the same equations as the CS stepper.  Always RK_NSA
 * (13) of them: the model description fixes the count and one FMU embeds rockets with and
 * without attitude; a rocket flown as the point mass (RkFlight ns = RK_NS) holds the last 6 at
 * 0 with derivative 0 (description.py ROCKET_STATES).
 * The discrete state is RkState's segment, on_rail, moved, past_apogee, landed and rail_exited;
 * it changes only in model_me_event_update:
 *   pad (on_rail, !moved): the derivative moves only the mass; liftoff = RK_G_LIFTOFF >= 0;
 *   rail (on_rail, moved): rail params (motion along the rail); the rail exit (RK_G_LEAVE >= 0,
 *     an event only) and the hold's end (RK_G_RAIL >= 0: free flight from then on);
 *   free flight: apogee (vertical speed <= 0: past_apogee), landing (altitude <= 0: altitude set
 *     to 0, frozen, terminateSimulation);
 *   time events: the segment's end (burnout, separation, ignition: the mass jumps) and the thrust
 *     curve's interior knots (no discrete change: the host's integrator restarts at the kink, as
 *     the CS stepper ends its steps there);
 *   step event (pp frame): a heading to align (the stepper's _align_heading at a step's start). */

#define N_IND 5
enum { Z_LIFTOFF, Z_LEAVE, Z_RAIL, Z_APOGEE, Z_LANDING };

#define N_STATES RK_NSA

size_t model_n_states(void *m) { (void)m; return N_STATES; }
size_t model_n_indicators(void *m) { (void)m; return N_IND; }

static double g_of(const Rocket *r, const RkParams *p, int kind)
{
    RkEventSpec ev;
    ev.kind = kind; ev.frame = r->f.frame; ev.rail_len = r->f.rail_len; ev.ls = r->data->model.structure_length_m;
    ev.watch = 0.0;
    return rk_g_event(p, &ev, r->s.st.t, r->s.st.y);
}

static void me_params(const Rocket *r, RkParams *p)
{
    rk_flight_params(&r->f, r->s.st.segment, r->s.st.on_rail, &r->s.in, p);
}

/* the derivative at the current (t, y), forces cached for rk_outputs */
static void me_derivatives(Rocket *r, double *dx)
{
    RkState *st = &r->s.st;
    RkParams p;
    double fr[RK_NF] = {0.0};
    int j, ns = r->f.ns;
    for (j = 0; j < N_STATES; j++) dx[j] = 0.0; /* a point mass' last 6: held */
    if (st->landed) return;
    me_params(r, &p);
    rk_deriv(&p, r->f.frame, st->t, st->y, dx, fr); /* ns components, RK_NF_OF(ns) forces */
    if (r->s.me) { /* a CS state's cache is the stepper's: left as it is */
        memcpy(st->k1, dx, (size_t)ns * sizeof *dx);
        memcpy(st->fr, fr, sizeof st->fr);
        st->cached = 1;
        st->cache_in = r->s.in;
    }
    if (st->on_rail && !st->moved) { /* held on the pad: only propellant changes (the axis too is held) */
        double dm = dx[4];
        for (j = 0; j < N_STATES; j++) dx[j] = 0.0;
        dx[4] = dm;
    }
}

static int need_init(Rocket *r, const char *fn)
{
    if (r->s.initialized) return 0;
    ERR(r, "RocketFMU: %s before a successful initialization", fn);
    return 1;
}

int model_me_begin(void *m)
{
    Rocket *r = m;
    RkEvent ev[8];
    int n, i;
    if (need_init(r, "Model Exchange start")) return RK_ERROR;
    if (r->s.set_in.brake > 0.0 && !r->data->model.has_brake) { /* a level set before initialization */
        refuse_level(r, r->s.set_in.brake, 1);
        return RK_ERROR;
    }
    r->s.me = 1;
    r->s.in = r->s.set_in;
    n = rk_start(&r->f, &r->s.st, ev); /* the same state exit_init made, now with its events */
    for (i = 0; i < n && i < 8; i++)
        rk_logf(r->lg, RK_OK, "logEvents", "RocketFMU: %s at t = %.6f s", rk_event_names[ev[i].kind],
                ev[i].t + r->s.start_time);
    r->s.st.cached = 0;
    r->out_valid = 0;
    return RK_OK;
}

int model_me_set_time(void *m, double t)
{
    Rocket *r = m;
    if (need_init(r, "fmi2SetTime")) return RK_ERROR;
    r->s.st.t = t - r->s.start_time;
    r->s.st.cached = 0;
    r->out_valid = 0;
    return RK_OK;
}

int model_me_get_states(void *m, double *x)
{
    Rocket *r = m;
    if (!r->s.initialized) { /* before initialization: rk_start's state is not made yet */
        memset(x, 0, N_STATES * sizeof *x);
        return RK_OK;
    }
    memcpy(x, r->s.st.y, N_STATES * sizeof *x);
    return RK_OK;
}

int model_me_set_states(void *m, const double *x)
{
    Rocket *r = m;
    int j;
    if (need_init(r, "fmi2SetContinuousStates")) return RK_ERROR;
    for (j = 0; j < N_STATES; j++) {
        if (!isfinite(x[j])) {
            ERR(r, "RocketFMU: fmi2SetContinuousStates: x[%d] = %.17g refused: states must be finite", j, x[j]);
            return RK_ERROR;
        }
    }
    if (x[4] <= 0.0) {
        ERR(r, "RocketFMU: fmi2SetContinuousStates: mass x[4] = %.17g kg refused: must be > 0", x[4]);
        return RK_ERROR;
    }
    if (r->f.ns == RK_NSA && !(x[7] * x[7] + x[8] * x[8] + x[9] * x[9] > 0.0)) {
        ERR(r, "RocketFMU: fmi2SetContinuousStates: the axis x[7..9] = (%.17g, %.17g, %.17g) refused: must be a "
               "nonzero vector (it is normalized where used)", x[7], x[8], x[9]);
        return RK_ERROR;
    }
    memcpy(r->s.st.y, x, N_STATES * sizeof *x);
    r->s.st.cached = 0;
    r->out_valid = 0;
    return RK_OK;
}

int model_me_nominals(void *m, double *x)
{
    Rocket *r = m;
    /* typical magnitudes: the host's absolute tolerance is its relative one times these */
    double m0 = r->data && r->s.initialized ? r->data->model.seg[0].mass_start : 1.0;
    if (r->s.par.frame == 2) { x[0] = 100.0; x[1] = 1.0; x[5] = 1.0; }
    else { x[0] = 100.0; x[1] = 100.0; x[5] = 10.0; }
    x[2] = 1000.0; x[3] = 1000.0; x[4] = m0 > 0.0 ? m0 : 1.0; x[6] = 100.0;
    /* the axis: a unit vector; its angular velocity: rad/s (a weathercocking rocket's pitch
     * oscillation is of a few rad/s) */
    x[7] = x[8] = x[9] = 1.0;
    x[10] = x[11] = x[12] = 1.0;
    return RK_OK;
}

int model_me_derivatives(void *m, double *dx)
{
    Rocket *r = m;
    if (need_init(r, "fmi2GetDerivatives")) return RK_ERROR;
    me_derivatives(r, dx);
    return RK_OK;
}

int model_me_indicators(void *m, double *z)
{
    Rocket *r = m;
    const RkState *st = &r->s.st;
    RkParams p;
    if (need_init(r, "fmi2GetEventIndicators")) return RK_ERROR;
    z[Z_LIFTOFF] = z[Z_LEAVE] = z[Z_RAIL] = 1.0;
    z[Z_APOGEE] = -1.0;
    z[Z_LANDING] = st->landed ? -1.0 : 1.0;
    if (st->landed) return RK_OK;
    me_params(r, &p);
    if (st->on_rail && !st->moved) z[Z_LIFTOFF] = g_of(r, &p, RK_G_LIFTOFF);
    else if (st->on_rail) {
        if (!r->s.rail_exited) z[Z_LEAVE] = g_of(r, &p, RK_G_LEAVE);
        z[Z_RAIL] = g_of(r, &p, RK_G_RAIL);
    } else {
        if (!st->past_apogee) z[Z_APOGEE] = g_of(r, &p, RK_G_APOGEE);
        z[Z_LANDING] = st->y[3];
    }
    return RK_OK;
}

static void me_log(Rocket *r, const RkEvent *e)
{
    rk_logf(r->lg, RK_OK, "logEvents", "RocketFMU: %s at t = %.9f s, altitude %.3f m", rk_event_names[e->kind],
            e->t + r->s.start_time, e->h);
}

static void me_event(Rocket *r, int kind)
{
    RkEvent e;
    rk_state_event(&r->f, kind, &r->s.st, &e);
    me_log(r, &e);
}

/* pp frame, free flight: the stepper's _align_heading condition and the aligned heading */
static int heading_to_align(Rocket *r, double *psi)
{
    RkState *st = &r->s.st;
    double dx[RK_NSA], VH = r->data->model.k.V_HOLD, vh;
    if (r->f.frame != 1 || st->on_rail || st->landed) return 0;
    me_derivatives(r, dx);
    vh = st->y[0] * cos(st->y[1]);
    if (st->fr[7] != 0.0 && -VH < vh && vh < VH && (st->y[0] > VH || st->y[0] < -VH)) {
        double ax = st->fr[0], ac = st->fr[7];
        if (ac * cos(st->y[5]) - ax * sin(st->y[5]) != 0.0) { *psi = atan2(ac, ax); return *psi != st->y[5]; }
    }
    return 0;
}

static double seg_tol(double t) { return 1e-12 * (fabs(t) > 1.0 ? fabs(t) : 1.0); }

/* One pass of the discrete changes due now; returns 1 when something changed.  *vals: the
 * continuous states changed. */
static int me_discrete_pass(Rocket *r, int *vals)
{
    RkState *st = &r->s.st;
    const RkModel *md = &r->data->model;
    RkParams p;
    double psi;
    if (st->landed) return 0;
    if (st->segment + 1 < md->nseg && st->t >= md->seg[st->segment].t_end - seg_tol(st->t)) {
        RkEvent ev[16];
        int nev = 0, i;
        rk_next_segment(&r->f, st, &r->s.in, ev, 16, &nev);
        for (i = 0; i < nev && i < 16; i++) me_log(r, &ev[i]);
        st->cached = 0;
        *vals = 1;
        return 1;
    }
    me_params(r, &p);
    if (st->on_rail && !st->moved) {
        if (g_of(r, &p, RK_G_LIFTOFF) >= 0.0) {
            st->moved = 1;
            me_event(r, RK_EV_LIFTOFF);
            if (r->f.rail_len <= 0.0) { r->s.rail_exited = 1; me_event(r, RK_EV_RAIL_EXIT); }
            return 1;
        }
        return 0;
    }
    if (st->on_rail) {
        int changed = 0;
        if (!r->s.rail_exited && g_of(r, &p, RK_G_LEAVE) >= 0.0) {
            r->s.rail_exited = 1;
            me_event(r, RK_EV_RAIL_EXIT);
            changed = 1;
        }
        if (g_of(r, &p, RK_G_RAIL) >= 0.0) {
            st->on_rail = 0;
            st->cached = 0;
            me_event(r, RK_EV_HOLD_END);
            changed = 1;
        }
        return changed;
    }
    if (!st->past_apogee && g_of(r, &p, RK_G_APOGEE) <= 0.0) {
        st->past_apogee = 1;
        if (st->y[3] > st->max_alt) st->max_alt = st->y[3];
        r->s.apogee_time = st->t + r->s.start_time;
        me_event(r, RK_EV_APOGEE);
        return 1;
    }
    if (st->y[3] <= 0.0 && g_of(r, &p, RK_G_APOGEE) <= 0.0) {
        RkEvent e;
        st->y[3] = 0.0; /* on the ground: the integrator's residual removed, as the stepper does */
        st->landed = 1;
        st->past_apogee = 1;
        st->cached = 0;
        rk_state_event(&r->f, RK_EV_LANDING, st, &e);
        r->s.landing_time = st->t + r->s.start_time;
        r->s.landing_speed = rk_event_speed(&e);
        me_log(r, &e);
        *vals = 1;
        return 1;
    }
    if (heading_to_align(r, &psi)) {
        st->y[5] = psi;
        st->cached = 0;
        *vals = 1;
        return 1;
    }
    return 0;
}

/* the next time event (model time): the segment's end or the next interior thrust-curve knot */
static int me_next_time(const Rocket *r, double *t_next)
{
    const RkState *st = &r->s.st;
    const RkSegment *sg;
    double t = st->t, best = INFINITY;
    if (st->landed) return 0;
    sg = &r->data->model.seg[st->segment];
    if (st->segment + 1 < r->data->model.nseg && isfinite(sg->t_end)) best = sg->t_end;
    if (sg->nk) {
        int i = rk_bisect_right(sg->knots, sg->nk, t + seg_tol(t));
        if (i < sg->nk && sg->knots[i] < best) best = sg->knots[i];
    }
    if (!isfinite(best)) return 0;
    *t_next = best;
    return 1;
}

int model_me_event_update(void *m, RkEventInfo *info)
{
    Rocket *r = m;
    int i, vals = 0;
    double tn;
    if (need_init(r, "fmi2NewDiscreteStates")) return RK_ERROR;
    memset(info, 0, sizeof *info);
    if (r->s.st.y[3] > r->s.st.max_alt) r->s.st.max_alt = r->s.st.y[3];
    for (i = 0; i < 64 && me_discrete_pass(r, &vals); i++) {}
    r->out_valid = 0;
    info->values_changed = vals;
    info->terminate_simulation = r->s.st.landed;
    if (me_next_time(r, &tn)) {
        info->next_event_time_defined = 1;
        info->next_event_time = tn + r->s.start_time;
    }
    return RK_OK;
}

int model_me_step_completed(void *m, int *enter_event_mode, int *terminate)
{
    Rocket *r = m;
    RkState *st = &r->s.st;
    State keep;
    int vals = 0;
    if (need_init(r, "fmi2CompletedIntegratorStep")) return RK_ERROR;
    if (st->y[3] > st->max_alt) st->max_alt = st->y[3];
    /* a change due that the host's root finding missed, or a heading to align: a step event.
     * Found by a trial pass on a copy, without logging. */
    keep = r->s;
    {
        const RkLogger *lg = r->lg;
        RkLogger quiet = {NULL, NULL};
        r->lg = &quiet;
        *enter_event_mode = me_discrete_pass(r, &vals);
        r->lg = lg;
    }
    r->s = keep;
    r->out_valid = 0;
    *terminate = st->landed;
    return RK_OK;
}
