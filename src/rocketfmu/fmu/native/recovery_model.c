/*
 * The Recovery FMU's model over model.h: the C port, statement for statement, of
 * rocketfmu.flight.recovery.update and deployed_cd_area (drogue after apogee, main below an
 * altitude), with the Python Recovery FMU's doStep (fmu_build/rocketfmu_recovery.py,
 * fmu/slaves.py RecoveryModel): the inputs at the step's start, stamped with the host's
 * currentCommunicationPoint (host time, not time since startTime, as the Python FMU does).
 * The parameters' start values come from resources/rocketfmu-native.txt (start.<name>, hex
 * doubles): one binary serves every rocket's Recovery FMU.
 */
#if defined(__clang__)
/* Exactness with the Python logic: no a + b*c fused into one rounding (clang fuses within an
 * expression by default; gcc -std=c99 does not fuse). */
#pragma STDC FP_CONTRACT OFF
#endif

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "recovery_vars.h"
#include "rkrecovery.h"
#include "resources.h"

const char *const model_interface = MODEL_INTERFACE;

#define N_PAR 5
/* Parameter index -> value reference, FMI name, RecoverySettings field (for its messages). */
static const unsigned PAR_VR[N_PAR] = {VR_drogue_cd_area, VR_drogue_delay, VR_main_cd_area, VR_main_altitude,
                                       VR_main_delay};
static const char *const PAR_NAME[N_PAR] = {"drogue_cd_area", "drogue_delay", "main_cd_area", "main_altitude",
                                            "main_delay"};
static const char *const PAR_FIELD[N_PAR] = {"drogue_cd_area_m2", "drogue_delay_s", "main_cd_area_m2",
                                             "main_altitude_m", "main_delay_s"};

static const char *const NAMES[N_VARS] = {
    [VR_drogue_cd_area] = "drogue_cd_area", [VR_drogue_delay] = "drogue_delay",
    [VR_main_cd_area] = "main_cd_area",     [VR_main_altitude] = "main_altitude",
    [VR_main_delay] = "main_delay",         [VR_altitude] = "altitude",
    [VR_vertical_velocity] = "vertical_velocity", [VR_cd_area] = "cd_area",
    [VR_drogue_deployed] = "drogue_deployed", [VR_main_deployed] = "main_deployed",
    [VR_drogue_time] = "drogue_time",       [VR_main_time] = "main_time",
    [VR_apogee_time] = "apogee_time",
};

/* RecoveryState and the rest of the model's state: plain bytes (model_get_state copies it). */
typedef struct {
    double par[N_PAR]; /* m2, s, m2, m, s */
    double altitude_m, vertical_velocity_m_s;
    RkRecoveryState rs; /* core/native/rkrecovery.h */
    int32_t initialized, me; /* me: a Model Exchange instance (model_me_begin) */
    double start_time_s; /* fmi2SetupExperiment's; not used by the logic (host time is) */
    double time_s;       /* Model Exchange: the host time of fmi2SetTime */
    int32_t rising, pad_; /* Model Exchange: a vertical velocity > 0 seen at an accepted step or event */
} State;

typedef struct {
    State s;
    double start[N_PAR]; /* the resources file's start values */
    const RkLogger *lg;
} Recovery;

#define LOG_ERR(r, ...) rk_logf((r)->lg, RK_ERROR, "logStatusError", __VA_ARGS__)

static int par_index(unsigned vr) {
    int i;
    for (i = 0; i < N_PAR; i++)
        if (PAR_VR[i] == vr) return i;
    return -1;
}

/* RecoverySettings.problems' test: a finite number >= 0. */
static int par_ok(double v) { return v >= 0.0 && v == v && v != INFINITY; }

/* One RecoverySettings.problems line: "<field> = <repr> must be a finite number >= 0". */
static void problem(char *buf, size_t n, int i, double v) {
    char num[32];
    rk_format_double(v, num, sizeof num);
    snprintf(buf, n, "%s = %s must be a finite number >= 0", PAR_FIELD[i], num);
}

static void fresh(Recovery *r) {
    memset(&r->s, 0, sizeof r->s);
    memcpy(r->s.par, r->start, sizeof r->start);
}

void *model_new(const char *resources, const RkLogger *lg) {
    RkRes *res = rk_res_load(resources, lg);
    Recovery *r;
    const char *model;
    char key[64], line[160];
    int i, bad = 0;
    if (!res) return NULL;
    model = rk_res_get(res, "model");
    if (!model || strcmp(model, "Recovery") != 0) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s/%s: model=%s, this binary is the Recovery model", resources,
                RK_RESOURCES_FILE, model ? model : "(missing)");
        rk_res_free(res);
        return NULL;
    }
    r = (Recovery *)calloc(1, sizeof *r);
    if (!r) {
        rk_logf(lg, RK_ERROR, "logStatusError", "Recovery: out of memory");
        rk_res_free(res);
        return NULL;
    }
    r->lg = lg;
    for (i = 0; i < N_PAR; i++) {
        snprintf(key, sizeof key, "start.%s", PAR_NAME[i]);
        if (rk_res_get_double(res, key, &r->start[i]) != RK_OK) {
            bad = 1;
        } else if (!par_ok(r->start[i])) {
            problem(line, sizeof line, i, r->start[i]);
            rk_logf(lg, RK_ERROR, "logStatusError", "%s/%s: %s: %s", resources, RK_RESOURCES_FILE, key, line);
            bad = 1;
        }
    }
    rk_res_free(res);
    if (bad) {
        free(r);
        return NULL;
    }
    fresh(r);
    return r;
}

void model_free(void *m) { free(m); }

int model_reset(void *m) {
    fresh((Recovery *)m);
    return RK_OK;
}

int model_setup(void *m, double start_time_s) {
    ((Recovery *)m)->s.start_time_s = start_time_s;
    return RK_OK;
}

int model_exit_init(void *m) {
    Recovery *r = (Recovery *)m;
    char msg[1024], line[160];
    size_t used;
    int i, n = 0;
    /* As the Python FMU reports a ConfigError: "Recovery: recovery: <problems joined by '; '>" */
    used = (size_t)snprintf(msg, sizeof msg, "Recovery: recovery: ");
    for (i = 0; i < N_PAR; i++) {
        if (par_ok(r->s.par[i])) continue;
        problem(line, sizeof line, i, r->s.par[i]);
        if (used < sizeof msg) used += (size_t)snprintf(msg + used, sizeof msg - used, "%s%s", n ? "; " : "", line);
        n++;
    }
    if (n) {
        LOG_ERR(r, "%s", msg);
        return RK_ERROR;
    }
    r->s.initialized = 1;
    return RK_OK;
}

static void log_event(Recovery *r, const char *what, double t) {
    char num[32];
    rk_format_double(t, num, sizeof num);
    rk_logf(r->lg, RK_OK, "logEvents", "Recovery: %s t = %s s", what, num);
}

int model_do_step(void *m, double t, double h) {
    Recovery *r = (Recovery *)m;
    State before;
    (void)h; /* the logic samples at the step's start */
    if (!r->s.initialized) {
        LOG_ERR(r, "Recovery: doStep before a successful initialization");
        return RK_ERROR;
    }
    before = r->s;
    rk_recovery_update(r->s.par, &r->s.rs, t, r->s.altitude_m, r->s.vertical_velocity_m_s);
    /* Events for a host that enabled logEvents (fmi2Functions.c filters by category). */
    if (r->s.rs.apogee_time_s.set && !before.rs.apogee_time_s.set) log_event(r, "apogee detected at", r->s.rs.apogee_time_s.v);
    if (r->s.rs.main_trigger_time_s.set && !before.rs.main_trigger_time_s.set)
        log_event(r, "below main_altitude at", r->s.rs.main_trigger_time_s.v);
    if (r->s.rs.drogue_time_s.set && !before.rs.drogue_time_s.set) log_event(r, "drogue deployed at", r->s.rs.drogue_time_s.v);
    if (r->s.rs.main_time_s.set && !before.rs.main_time_s.set) log_event(r, "main deployed at", r->s.rs.main_time_s.v);
    return RK_OK;
}

/* The earliest pending deployment, as model_me_event_update announces it: apogee + drogue_delay
 * before the drogue, the main's trigger + main_delay before the main (host time).  A trigger the
 * next step will record (rk_recovery_update samples at a step's start) is not anticipated: its
 * deployment is announced after that step, one step ahead whenever main_delay >= the step. */
double model_cs_next_event_time(void *m) {
    const State *s = &((Recovery *)m)->s;
    double next = NAN;
    if (!s->initialized || s->me) return NAN;
    if (s->par[RK_DROGUE_CD_AREA] > 0.0 && s->rs.apogee_time_s.set && !s->rs.drogue_time_s.set)
        next = s->rs.apogee_time_s.v + s->par[RK_DROGUE_DELAY];
    if (s->par[RK_MAIN_CD_AREA] > 0.0 && s->rs.main_trigger_time_s.set && !s->rs.main_time_s.set) {
        double d = s->rs.main_trigger_time_s.v + s->par[RK_MAIN_DELAY];
        if (!(d >= next)) next = d; /* also when next is NaN */
    }
    return next;
}

int model_terminated(void *m) {
    (void)m;
    return 0; /* the logic has no end: the host stops it */
}

static int known(unsigned vr) { return vr < N_VARS && NAMES[vr] != NULL; }

static int is_real(unsigned vr) { return known(vr) && vr != VR_drogue_deployed && vr != VR_main_deployed; }

static int is_boolean(unsigned vr) { return vr == VR_drogue_deployed || vr == VR_main_deployed; }

static int is_output(unsigned vr) {
    return vr == VR_cd_area || vr == VR_drogue_deployed || vr == VR_main_deployed || vr == VR_drogue_time
           || vr == VR_main_time || vr == VR_apogee_time;
}

static int wrong_type(Recovery *r, unsigned vr, const char *type) {
    if (!known(vr)) LOG_ERR(r, "Recovery: no variable has valueReference %u", vr);
    else LOG_ERR(r, "Recovery: %s (valueReference %u) is not a %s", NAMES[vr], vr, type);
    return RK_ERROR;
}

static double time_or_minus_one(RkOpt o) { return o.set ? o.v : -1.0; }

int model_get_real(void *m, unsigned vr, double *value) {
    Recovery *r = (Recovery *)m;
    int i = par_index(vr);
    if (!is_real(vr)) return wrong_type(r, vr, "Real");
    if (i >= 0) *value = r->s.par[i];
    else if (vr == VR_altitude) *value = r->s.altitude_m;
    else if (vr == VR_vertical_velocity) *value = r->s.vertical_velocity_m_s;
    else if (vr == VR_cd_area) *value = rk_recovery_cd_area(r->s.par, &r->s.rs);
    else if (vr == VR_drogue_time) *value = time_or_minus_one(r->s.rs.drogue_time_s);
    else if (vr == VR_main_time) *value = time_or_minus_one(r->s.rs.main_time_s);
    else *value = time_or_minus_one(r->s.rs.apogee_time_s); /* VR_apogee_time */
    return RK_OK;
}

int model_get_boolean(void *m, unsigned vr, int *value) {
    Recovery *r = (Recovery *)m;
    if (!is_boolean(vr)) return wrong_type(r, vr, "Boolean");
    *value = vr == VR_drogue_deployed ? r->s.rs.drogue_time_s.set : r->s.rs.main_time_s.set;
    return RK_OK;
}

int model_get_integer(void *m, unsigned vr, int *value) {
    (void)value;
    return wrong_type((Recovery *)m, vr, "Integer");
}

int model_get_string(void *m, unsigned vr, const char **value) {
    (void)value;
    return wrong_type((Recovery *)m, vr, "String");
}

int model_set_real(void *m, unsigned vr, double value, int initialized) {
    Recovery *r = (Recovery *)m;
    int i = par_index(vr);
    char num[32], line[160];
    if (!is_real(vr)) return wrong_type(r, vr, "Real");
    if (is_output(vr)) {
        LOG_ERR(r, "Recovery: %s is an output; it cannot be set", NAMES[vr]);
        return RK_ERROR;
    }
    rk_format_double(value, num, sizeof num);
    if (i >= 0) {
        if (initialized) {
            LOG_ERR(r, "Recovery: %s = %s refused: a fixed parameter cannot be set after initialization", NAMES[vr],
                    num);
            return RK_ERROR;
        }
        if (!par_ok(value)) {
            problem(line, sizeof line, i, value);
            LOG_ERR(r, "Recovery: recovery: %s (parameter %s, valueReference %u)", line, NAMES[vr], vr);
            return RK_ERROR;
        }
        r->s.par[i] = value;
        return RK_OK;
    }
    if (!isfinite(value)) {
        LOG_ERR(r, "Recovery: %s = %s refused: an input must be finite", NAMES[vr], num);
        return RK_ERROR;
    }
    if (vr == VR_altitude) r->s.altitude_m = value;
    else r->s.vertical_velocity_m_s = value;
    return RK_OK;
}

int model_set_boolean(void *m, unsigned vr, int value, int initialized) {
    Recovery *r = (Recovery *)m;
    (void)value;
    (void)initialized;
    if (!is_boolean(vr)) return wrong_type(r, vr, "Boolean");
    LOG_ERR(r, "Recovery: %s is an output; it cannot be set", NAMES[vr]);
    return RK_ERROR;
}

int model_set_integer(void *m, unsigned vr, int value, int initialized) {
    (void)value;
    (void)initialized;
    return wrong_type((Recovery *)m, vr, "Integer");
}

int model_set_string(void *m, unsigned vr, const char *value, int initialized) {
    (void)value;
    (void)initialized;
    return wrong_type((Recovery *)m, vr, "String");
}

size_t model_state_size(void *m) {
    (void)m;
    return sizeof(State);
}

int model_get_state(void *m, void *buffer) {
    memcpy(buffer, &((Recovery *)m)->s, sizeof(State));
    return RK_OK;
}

static int opt_ok(RkOpt o) { return (o.set == 0 || o.set == 1) && (!o.set || isfinite(o.v)); }

/* A Recovery state is complete (parameters included): it is restored whole.  Bytes that no
 * state of this model can hold are refused. */
int model_set_state(void *m, const void *buffer) {
    Recovery *r = (Recovery *)m;
    State s;
    int i, ok = 1;
    memcpy(&s, buffer, sizeof s);
    for (i = 0; i < N_PAR; i++) ok = ok && par_ok(s.par[i]);
    ok = ok && isfinite(s.altitude_m) && isfinite(s.vertical_velocity_m_s) && opt_ok(s.rs.t_prev) && opt_ok(s.rs.vy_prev)
         && opt_ok(s.rs.apogee_time_s) && opt_ok(s.rs.main_trigger_time_s) && opt_ok(s.rs.drogue_time_s)
         && opt_ok(s.rs.main_time_s) && (s.initialized == 0 || s.initialized == 1) && isfinite(s.start_time_s) && (s.me == 0 || s.me == 1)
         && (s.rising == 0 || s.rising == 1) && isfinite(s.time_s);
    if (!ok) {
        LOG_ERR(r, "Recovery: the FMU state's bytes are not a Recovery state (a parameter, input or time out of "
                   "range)");
        return RK_ERROR;
    }
    r->s = s;
    return RK_OK;
}

/* ---- Model Exchange (model.h) ----
 * No continuous states: the logic is discrete, its inputs (altitude, vertical_velocity) are set by
 * the host, its outputs change only in event mode (model_me_event_update).
 * Event indicators: 0 the vertical velocity until apogee is seen (apogee: from > 0 to <= 0);
 * 1 altitude - main_altitude after apogee until the main's trigger (from > 0 to <= 0).
 * Time events: apogee + drogue_delay (drogue), trigger + main_delay (main).
 * apogee_time is the event instant: the host time of the event mode in which the vertical
 * velocity is first seen <= 0 after a positive one (with a root-finding host: where the velocity
 * crosses 0).  Co-Simulation interpolates it linearly between the two samples around the sign
 * change instead (recovery.update), so the two differ by the host's root-location error (ME) or
 * by the interpolation's error within one communication step (CS).  The main's trigger is the
 * event instant where altitude <= main_altitude (CS: the first sample below it, strictly). */

size_t model_n_states(void *m) { (void)m; return 0; }
size_t model_n_indicators(void *m) { (void)m; return 2; }

int model_me_begin(void *m) {
    Recovery *r = (Recovery *)m;
    r->s.me = 1;
    r->s.time_s = r->s.start_time_s;
    return RK_OK;
}

int model_me_set_time(void *m, double t) {
    ((Recovery *)m)->s.time_s = t;
    return RK_OK;
}

int model_me_get_states(void *m, double *x) { (void)m; (void)x; return RK_OK; }
int model_me_set_states(void *m, const double *x) { (void)m; (void)x; return RK_OK; }
int model_me_nominals(void *m, double *x) { (void)m; (void)x; return RK_OK; }
int model_me_derivatives(void *m, double *dx) { (void)m; (void)dx; return RK_OK; }

int model_me_indicators(void *m, double *z) {
    const State *s = &((Recovery *)m)->s;
    z[0] = s->rs.apogee_time_s.set ? -1.0 : s->vertical_velocity_m_s;
    z[1] = (s->rs.apogee_time_s.set && !s->rs.main_trigger_time_s.set)
               ? s->altitude_m - s->par[RK_MAIN_ALTITUDE]
               : (s->rs.main_trigger_time_s.set ? -1.0 : 1.0);
    return RK_OK;
}

/* A deployment due at or before t: within 1e-12 relative of it (a host's time sums) */
static int due(double t, double at) { return t >= at - 1e-12 * (fabs(at) > 1.0 ? fabs(at) : 1.0); }

static RkOpt opt(double v) {
    RkOpt o;
    o.v = v;
    o.set = 1;
    o.pad_ = 0;
    return o;
}

/* The changes due at the current time; returns 1 when something changed.  log: 0 for a trial. */
static int me_pass(Recovery *r, int log) {
    State *s = &r->s;
    RkRecoveryState *rs = &s->rs;
    double t = s->time_s;
    int changed = 0;
    if (s->vertical_velocity_m_s > 0.0) s->rising = 1;
    if (!rs->apogee_time_s.set && s->rising && s->vertical_velocity_m_s <= 0.0) {
        rs->apogee_time_s = opt(t);
        changed = 1;
        if (log) log_event(r, "apogee detected at", t);
    }
    if (rs->apogee_time_s.set) {
        if (!rs->main_trigger_time_s.set && s->altitude_m <= s->par[RK_MAIN_ALTITUDE]) {
            rs->main_trigger_time_s = opt(t);
            changed = 1;
            if (log) log_event(r, "below main_altitude at", t);
        }
        if (!rs->drogue_time_s.set && s->par[RK_DROGUE_CD_AREA] > 0.0
            && due(t, rs->apogee_time_s.v + s->par[RK_DROGUE_DELAY])) {
            rs->drogue_time_s = opt(t);
            changed = 1;
            if (log) log_event(r, "drogue deployed at", t);
        }
        if (!rs->main_time_s.set && s->par[RK_MAIN_CD_AREA] > 0.0 && rs->main_trigger_time_s.set
            && due(t, rs->main_trigger_time_s.v + s->par[RK_MAIN_DELAY])) {
            rs->main_time_s = opt(t);
            changed = 1;
            if (log) log_event(r, "main deployed at", t);
        }
    }
    return changed;
}

int model_me_event_update(void *m, RkEventInfo *info) {
    Recovery *r = (Recovery *)m;
    const State *s = &r->s;
    double next = INFINITY;
    int i;
    memset(info, 0, sizeof *info);
    for (i = 0; i < 8 && me_pass(r, 1); i++) {}
    if (s->par[RK_DROGUE_CD_AREA] > 0.0 && s->rs.apogee_time_s.set && !s->rs.drogue_time_s.set)
        next = s->rs.apogee_time_s.v + s->par[RK_DROGUE_DELAY];
    if (s->par[RK_MAIN_CD_AREA] > 0.0 && s->rs.main_trigger_time_s.set && !s->rs.main_time_s.set) {
        double d = s->rs.main_trigger_time_s.v + s->par[RK_MAIN_DELAY];
        if (d < next) next = d;
    }
    if (isfinite(next)) {
        info->next_event_time_defined = 1;
        info->next_event_time = next;
    }
    return RK_OK;
}

int model_me_step_completed(void *m, int *enter_event_mode, int *terminate) {
    Recovery *r = (Recovery *)m;
    State keep = r->s;
    /* a change due now that no indicator or time event announced (a host without root finding):
     * a step event; found on a copy */
    *enter_event_mode = me_pass(r, 0);
    r->s = keep;
    if (r->s.vertical_velocity_m_s > 0.0) r->s.rising = 1;
    *terminate = 0;
    return RK_OK;
}
