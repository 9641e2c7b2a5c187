/*
 * AirbrakeController's model over model.h: the built-in air-brake controller (core/native/rkbrake.c,
 * the library's compiled controller, statement for statement with flight/airbrakes.py) of one
 * rocket, as the Python AirbrakeController FMU flies it (fmu/slaves.py AirbrakeControllerModel):
 * at doStep(t, h) every sampling instant k / rate <= t is sampled with the inputs at t, a
 * communication point within 1e-9 max(1, |t|) of an instant being that instant; the level holds
 * for the step.  Its noise is flight.airbrakes.NoiseSource's (splitmix64 and Box-Muller): a seed
 * gives the Python FMU's readings.
 *
 * Resources (rocketfmu-native.txt): rocket=<file in resources> (the rocket's data block, core.blob
 * version 3: its predictor and brakes' table), file.<setting> (the rocket file's [airbrakes]:
 * target_apogee, sampling_rate, max_rate (0: none), sensor_noise, sensor_delay, seed (< 0: none),
 * deploy_after_burnout as 0/1), schedule.n and schedule.t.<i>, schedule.level.<i>.  The
 * parameters start at -1, "the rocket file's" (as the Python FMU's), deploy_after_burnout at the
 * file's.
 */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "controller_vars.h"
#include "model.h"
#include "resources.h"
#include "rkbrake.h"
#include "rocket_data.h"

const char *const model_interface = MODEL_INTERFACE;

/* flight.airbrakes / flight.recovery constants */
#define DUE_TOLERANCE_S 1e-12
#define LAYER_M 200.0
#define LEVEL_TOL 1e-6
#define APOGEE_TOL_M 0.01
#define MAX_ITERATIONS 60
#define TIME_TOLERANCE 1e-9
#define MAX_SCHEDULE 256
#define MAX_RING 4096
#define MODE_SCHEDULE 1
#define MODE_TARGET 2

static const char *const NAMES[N_VARS] = {
    [VR_target_apogee] = "target_apogee", [VR_sampling_rate] = "sampling_rate", [VR_max_rate] = "max_rate",
    [VR_sensor_noise] = "sensor_noise",   [VR_sensor_delay] = "sensor_delay",   [VR_seed] = "seed",
    [VR_deploy_after_burnout] = "deploy_after_burnout", [VR_altitude] = "altitude",
    [VR_vertical_velocity] = "vertical_velocity", [VR_airbrake_level] = "airbrake_level",
    [VR_predicted_apogee] = "predicted_apogee", [VR_target] = "target", [VR_mode] = "mode",
    [VR_retracted] = "retracted",
};

/* The parameters (SI; -1: the rocket file's) */
typedef struct {
    double target_apogee, sampling_rate, max_rate, sensor_noise, sensor_delay;
    int32_t seed, deploy_after_burnout;
} Params;

/* Everything a host's get/set FMU state saves: plain bytes (the controller's pointers are set
 * again from the instance after a restore: fix()) */
typedef struct {
    Params par;
    double altitude_m, vertical_velocity_m_s, start_time_s, time_s, closed_m, target_m;
    int32_t initialized, me, mode, warned;
    RkBrakeCtl c;
    double ring[3 * MAX_RING];
} State;

typedef struct {
    State s;
    Params start;
    const RkLogger *lg;
    RkRocketData *data;
    RkBrakePredictor pred;
    double file_target, file_rate, file_max_rate, file_noise, file_delay, burnout_s;
    unsigned long long file_seed; /* the rocket file's seed (its low 64 bits), when file_has_seed */
    int32_t file_has_seed, file_deploy, nsch;
    double sch[2 * MAX_SCHEDULE];
} Ctl;

#define LOG_ERR(r, ...) rk_logf((r)->lg, RK_ERROR, "logStatusError", __VA_ARGS__)

static int known(unsigned vr) { return vr < N_VARS && NAMES[vr] != NULL; }
static int is_integer(unsigned vr) { return vr == VR_seed || vr == VR_mode; }
static int is_boolean(unsigned vr) { return vr == VR_deploy_after_burnout || vr == VR_retracted; }
static int is_real(unsigned vr) { return known(vr) && !is_integer(vr) && !is_boolean(vr); }
static int is_output(unsigned vr) {
    return vr == VR_airbrake_level || vr == VR_predicted_apogee || vr == VR_target || vr == VR_mode
           || vr == VR_retracted;
}
static int is_parameter(unsigned vr) {
    return vr == VR_target_apogee || vr == VR_sampling_rate || vr == VR_max_rate || vr == VR_sensor_noise
           || vr == VR_sensor_delay || vr == VR_seed || vr == VR_deploy_after_burnout;
}

static int wrong_type(Ctl *r, unsigned vr, const char *type) {
    if (!known(vr)) LOG_ERR(r, "AirbrakeController: no variable has valueReference %u", vr);
    else LOG_ERR(r, "AirbrakeController: %s (valueReference %u) is not a %s", NAMES[vr], vr, type);
    return RK_ERROR;
}

/* the controller's pointers into this instance (after model_exit_init and a state restore) */
static void fix(Ctl *r) {
    RkBrakeCtl *c = &r->s.c;
    int cap = c->cap > 0 ? c->cap : 1;
    c->rt = r->s.ring; c->rh = r->s.ring + cap; c->rv = r->s.ring + 2 * cap;
    c->sch_t = r->sch; c->sch_l = r->sch + MAX_SCHEDULE;
    c->pred = &r->pred;
}

static void fresh(Ctl *r) {
    memset(&r->s, 0, sizeof r->s);
    r->s.par = r->start;
    r->s.closed_m = -1.0;
    r->s.target_m = -1.0;
}

static int res_double(const RkRes *res, const char *key, double *out) { return rk_res_get_double(res, key, out); }

void *model_new(const char *resources, const RkLogger *lg) {
    RkRes *res = rk_res_load(resources, lg);
    Ctl *r;
    const char *model, *rocket;
    char key[64], err[512];
    double v, n;
    int i, bad = 0;
    if (!res) return NULL;
    model = rk_res_get(res, "model");
    if (!model || strcmp(model, "AirbrakeController") != 0) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s/%s: model=%s, this binary is the AirbrakeController model",
                resources, RK_RESOURCES_FILE, model ? model : "(missing)");
        rk_res_free(res);
        return NULL;
    }
    r = (Ctl *)calloc(1, sizeof *r);
    if (!r) {
        rk_logf(lg, RK_ERROR, "logStatusError", "AirbrakeController: out of memory");
        rk_res_free(res);
        return NULL;
    }
    r->lg = lg;
    bad |= res_double(res, "file.target_apogee", &r->file_target) != RK_OK;
    bad |= res_double(res, "file.sampling_rate", &r->file_rate) != RK_OK;
    bad |= res_double(res, "file.max_rate", &r->file_max_rate) != RK_OK;
    bad |= res_double(res, "file.sensor_noise", &r->file_noise) != RK_OK;
    bad |= res_double(res, "file.sensor_delay", &r->file_delay) != RK_OK;
    {
        /* the seed's decimal digits (exact: a double holds no seed >= 2^53), or "none" */
        const char *seed = rk_res_get(res, "file.seed");
        char *end = NULL;
        if (!seed) {
            rk_logf(lg, RK_ERROR, "logStatusError", "%s/%s: no file.seed key", resources, RK_RESOURCES_FILE);
            bad = 1;
        } else if (strcmp(seed, "none") == 0) {
            r->file_has_seed = 0;
        } else {
            r->file_seed = strtoull(seed, &end, 10);
            if (!end || *end || seed[0] < '0' || seed[0] > '9') {
                rk_logf(lg, RK_ERROR, "logStatusError", "%s/%s: file.seed = %s: decimal digits or none", resources,
                        RK_RESOURCES_FILE, seed);
                bad = 1;
            }
            r->file_has_seed = 1;
        }
    }
    bad |= res_double(res, "file.deploy_after_burnout", &v) != RK_OK;
    r->file_deploy = v != 0.0;
    bad |= res_double(res, "schedule.n", &n) != RK_OK;
    if (!bad && !(n >= 0.0 && n <= MAX_SCHEDULE)) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s/%s: schedule.n = %g: 0 to %d points", resources,
                RK_RESOURCES_FILE, n, MAX_SCHEDULE);
        bad = 1;
    }
    r->nsch = bad ? 0 : (int32_t)n;
    for (i = 0; !bad && i < r->nsch; i++) {
        snprintf(key, sizeof key, "schedule.t.%d", i);
        bad |= res_double(res, key, &r->sch[i]) != RK_OK;
        snprintf(key, sizeof key, "schedule.level.%d", i);
        bad |= res_double(res, key, &r->sch[MAX_SCHEDULE + i]) != RK_OK;
    }
    rocket = rk_res_get(res, "rocket");
    if (!bad && !rocket) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s/%s: no rocket= key (the rocket's data file)", resources,
                RK_RESOURCES_FILE);
        bad = 1;
    }
    if (!bad) {
        char *path = rk_path_join(resources, rocket);
        r->data = path ? rk_data_load(path, err, sizeof err) : NULL;
        free(path);
        if (!r->data) {
            rk_logf(lg, RK_ERROR, "logStatusError", "AirbrakeController: %s", path ? err : "out of memory");
            bad = 1;
        } else if (!r->data->model.has_brake) {
            rk_logf(lg, RK_ERROR, "logStatusError", "AirbrakeController: rocket %s has no air-brake table",
                    r->data->name);
            bad = 1;
        }
    }
    rk_res_free(res);
    if (bad) {
        rk_data_free(r->data);
        free(r);
        return NULL;
    }
    rk_brake_predictor_setup(&r->pred, &r->data->model, LAYER_M);
    /* flight.airbrakes.burnout_time_s: the start of the segment of kind final, 0 without one */
    r->burnout_s = 0.0;
    for (i = 0; i < r->data->model.nseg; i++)
        if (r->data->model.seg[i].kind == RK_SEG_FINAL) { r->burnout_s = r->data->model.seg[i].t_start; break; }
    r->start.target_apogee = r->start.sampling_rate = r->start.max_rate = -1.0;
    r->start.sensor_noise = r->start.sensor_delay = -1.0;
    r->start.seed = -1;
    r->start.deploy_after_burnout = r->file_deploy;
    fresh(r);
    return r;
}

void model_free(void *m) {
    Ctl *r = (Ctl *)m;
    if (!r) return;
    rk_data_free(r->data);
    free(r);
}

int model_reset(void *m) {
    fresh((Ctl *)m);
    return RK_OK;
}

int model_setup(void *m, double start_time_s) {
    ((Ctl *)m)->s.start_time_s = start_time_s;
    return RK_OK;
}

static int finite_par(Ctl *r, const char *name, double v, char *msg, size_t n, size_t *used) {
    char num[32];
    if (isfinite(v)) return 0;
    rk_format_double(v, num, sizeof num);
    *used += (size_t)snprintf(msg + *used, *used < n ? n - *used : 0, "%s%s = %s must be a finite number",
                              *used > 40 ? "; " : "", name, num);
    (void)r;
    return 1;
}

/* controller_settings: the parameters over the file's [airbrakes]; every problem in one line */
int model_exit_init(void *m) {
    Ctl *r = (Ctl *)m;
    const Params *p = &r->s.par;
    RkBrakeCtl *c = &r->s.c;
    char msg[1024];
    size_t used = (size_t)snprintf(msg, sizeof msg, "AirbrakeController parameters: ");
    size_t head = used;
    int bad = 0, kind;
    double target, rate, max_rate, noise, delay;
    unsigned long long seed = 0;
    int has_seed;
    bad |= finite_par(r, "target_apogee", p->target_apogee, msg, sizeof msg, &used);
    bad |= finite_par(r, "sampling_rate", p->sampling_rate, msg, sizeof msg, &used);
    bad |= finite_par(r, "max_rate", p->max_rate, msg, sizeof msg, &used);
    bad |= finite_par(r, "sensor_noise", p->sensor_noise, msg, sizeof msg, &used);
    bad |= finite_par(r, "sensor_delay", p->sensor_delay, msg, sizeof msg, &used);
    if (bad) {
        LOG_ERR(r, "%s", msg);
        return RK_ERROR;
    }
    target = p->target_apogee > 0.0 ? p->target_apogee : r->file_target;
    kind = target > 0.0 ? RK_BRAKE_APOGEE : RK_BRAKE_SCHEDULE;
    rate = p->sampling_rate > 0.0 ? p->sampling_rate : r->file_rate;
    max_rate = p->max_rate >= 0.0 ? p->max_rate : r->file_max_rate;
    noise = p->sensor_noise >= 0.0 ? p->sensor_noise : r->file_noise;
    delay = p->sensor_delay >= 0.0 ? p->sensor_delay : r->file_delay;
    /* the parameter (>= 0), else the rocket file's seed */
    has_seed = p->seed >= 0 || r->file_has_seed;
    if (p->seed >= 0) seed = (unsigned long long)p->seed;
    else if (r->file_has_seed) seed = r->file_seed;
    if (kind == RK_BRAKE_SCHEDULE && ((p->sensor_noise > 0.0) || (p->sensor_delay > 0.0))) {
        used += (size_t)snprintf(msg + used, used < sizeof msg ? sizeof msg - used : 0,
                                 "%ssensor_noise and sensor_delay apply to the built-in controller only: rocket %s "
                                 "flies a schedule (set target_apogee > 0 to fly the built-in controller)",
                                 used > head ? "; " : "", r->data->name);
        bad = 1;
    }
    if (kind == RK_BRAKE_SCHEDULE && r->nsch < 1) {
        used += (size_t)snprintf(msg + used, used < sizeof msg ? sizeof msg - used : 0,
                                 "%srocket %s has neither a schedule nor a target: set target_apogee > 0",
                                 used > head ? "; " : "", r->data->name);
        bad = 1;
    }
    if (!(rate > 0.0)) {
        used += (size_t)snprintf(msg + used, used < sizeof msg ? sizeof msg - used : 0,
                                 "%ssampling_rate_hz = %g must be a finite number > 0", used > head ? "; " : "", rate);
        bad = 1;
    }
    if (!(noise >= 0.0) || !(delay >= 0.0)) {
        used += (size_t)snprintf(msg + used, used < sizeof msg ? sizeof msg - used : 0,
                                 "%ssensor_noise_m and sensor_delay_s must be >= 0", used > head ? "; " : "");
        bad = 1;
    }
    if (!bad && rk_brake_ring_size(delay, rate) > MAX_RING) {
        used += (size_t)snprintf(msg + used, used < sizeof msg ? sizeof msg - used : 0,
                                 "%ssensor_delay = %g s at %g Hz keeps more than %d readings: a shorter delay or a "
                                 "lower rate", used > head ? "; " : "", delay, rate, MAX_RING - 4);
        bad = 1;
    }
    if (bad) {
        LOG_ERR(r, "%s", msg);
        return RK_ERROR;
    }
    if (kind == RK_BRAKE_APOGEE && !has_seed && noise > 0.0) {
        /* a fresh seed, drawn once per initialization (as the Python FMU): the instance is then
         * deterministic, so a restored FMU state goes on with the same noise */
        seed = ((unsigned long long)time(NULL) ^ ((unsigned long long)(uintptr_t)r >> 4)) & 0x7fffffffull;
    }
    memset(c, 0, sizeof *c);
    c->kind = kind;
    c->deploy_after_burnout = p->deploy_after_burnout != 0;
    c->nsch = kind == RK_BRAKE_SCHEDULE ? r->nsch : 0;
    c->rate = rate;
    c->period = 1.0 / rate;
    c->step = max_rate > 0.0 ? max_rate * c->period : INFINITY;
    c->burnout = r->burnout_s;
    c->tol = DUE_TOLERANCE_S;
    c->target = kind == RK_BRAKE_APOGEE ? target : 0.0;
    c->noise = kind == RK_BRAKE_APOGEE ? noise : 0.0;
    c->delay = kind == RK_BRAKE_APOGEE ? delay : 0.0;
    c->level_tol = LEVEL_TOL;
    c->apogee_tol = APOGEE_TOL_M;
    c->max_iter = MAX_ITERATIONS;
    c->rng = seed;
    c->cap = rk_brake_ring_size(c->delay, rate);
    c->n = 0;
    c->head = c->cap - 1;
    fix(r);
    r->s.mode = kind == RK_BRAKE_APOGEE ? MODE_TARGET : MODE_SCHEDULE;
    r->s.target_m = kind == RK_BRAKE_APOGEE ? target : -1.0;
    r->s.closed_m = -1.0;
    r->s.warned = 0;
    r->s.initialized = 1;
    return RK_OK;
}

/* AirbrakeControllerModel.sample_time: t snapped to k / rate within TIME_TOLERANCE max(1, |t|) */
static double sample_time(const RkBrakeCtl *c, double t) {
    double k = nearbyint(t * c->rate), tk = k / c->rate;
    return fabs(t - tk) <= TIME_TOLERANCE * (fabs(t) > 1.0 ? fabs(t) : 1.0) ? tk : t;
}

/* SampledAirbrakeController.sample at t with the inputs: the apogee rule, then every due instant */
/* t: host time; the controller's times (its instants, the burnout, the schedule) are from ignition,
 * the experiment's start (model time = host time - start time, as the RocketFMU's) */
static void sample(Ctl *r, double t) {
    RkBrakeCtl *c = &r->s.c;
    RkBrakeSample rec;
    t = sample_time(c, t - r->s.start_time_s);
    if (rk_brake_apogee(c, t, r->s.vertical_velocity_m_s, 0, &rec)) {
        rk_logf(r->lg, RK_OK, "logEvents", "AirbrakeController: apogee seen at t = %.6f s from the start: the brakes "
                "retract", t);
        return;
    }
    while (rk_brake_due(c, t)) {
        rk_brake_instant_sample(c, t, r->s.altitude_m, r->s.vertical_velocity_m_s, &rec);
        if (rec.predicted) r->s.closed_m = rec.closed;
    }
    if (c->reach_set && !r->s.warned) {
        r->s.warned = 1;
        if (!(c->reach_lo <= c->target && c->target <= c->reach_hi))
            rk_logf(r->lg, RK_WARNING, "logStatusWarning",
                    "AirbrakeController: [airbrakes] target_apogee_m = %g m is out of reach: at burnout (%.2f s) the "
                    "predicted apogee is %.1f m with the brakes fully open and %.1f m closed (reachable %.1f..%.1f m "
                    "AGL); the brakes stay %s", c->target, c->reach_t, c->reach_lo, c->reach_hi, c->reach_lo,
                    c->reach_hi, c->target < c->reach_lo ? "fully open" : "closed");
    }
}

int model_do_step(void *m, double t, double h) {
    Ctl *r = (Ctl *)m;
    (void)h; /* the controller samples at the step's start; the level holds for the step */
    if (!r->s.initialized) {
        LOG_ERR(r, "AirbrakeController: doStep before a successful initialization");
        return RK_ERROR;
    }
    sample(r, t);
    return RK_OK;
}

/* the next sampling instant (host time), NaN once retracted */
double model_cs_next_event_time(void *m) {
    const Ctl *r = (const Ctl *)m;
    if (!r->s.initialized || r->s.c.retracted) return NAN;
    return rk_brake_instant(&r->s.c, r->s.c.k) + r->s.start_time_s;
}

int model_terminated(void *m) {
    (void)m;
    return 0;
}

int model_get_real(void *m, unsigned vr, double *value) {
    Ctl *r = (Ctl *)m;
    const Params *p = &r->s.par;
    if (!is_real(vr)) return wrong_type(r, vr, "Real");
    switch (vr) {
    case VR_target_apogee: *value = p->target_apogee; break;
    case VR_sampling_rate: *value = p->sampling_rate; break;
    case VR_max_rate: *value = p->max_rate; break;
    case VR_sensor_noise: *value = p->sensor_noise; break;
    case VR_sensor_delay: *value = p->sensor_delay; break;
    case VR_altitude: *value = r->s.altitude_m; break;
    case VR_vertical_velocity: *value = r->s.vertical_velocity_m_s; break;
    case VR_airbrake_level: *value = r->s.c.level; break;
    case VR_predicted_apogee: *value = r->s.closed_m; break;
    default: *value = r->s.target_m; break; /* VR_target */
    }
    return RK_OK;
}

int model_get_integer(void *m, unsigned vr, int *value) {
    Ctl *r = (Ctl *)m;
    if (!is_integer(vr)) return wrong_type(r, vr, "Integer");
    *value = vr == VR_seed ? r->s.par.seed : r->s.mode;
    return RK_OK;
}

int model_get_boolean(void *m, unsigned vr, int *value) {
    Ctl *r = (Ctl *)m;
    if (!is_boolean(vr)) return wrong_type(r, vr, "Boolean");
    *value = vr == VR_deploy_after_burnout ? r->s.par.deploy_after_burnout != 0 : r->s.c.retracted != 0;
    return RK_OK;
}

int model_get_string(void *m, unsigned vr, const char **value) {
    (void)value;
    return wrong_type((Ctl *)m, vr, "String");
}

static int fixed_refused(Ctl *r, unsigned vr, const char *num) {
    LOG_ERR(r, "AirbrakeController: %s = %s refused: a fixed parameter cannot be set after initialization",
            NAMES[vr], num);
    return RK_ERROR;
}

int model_set_real(void *m, unsigned vr, double value, int initialized) {
    Ctl *r = (Ctl *)m;
    Params *p = &r->s.par;
    char num[32];
    if (!is_real(vr)) return wrong_type(r, vr, "Real");
    rk_format_double(value, num, sizeof num);
    if (is_output(vr)) {
        LOG_ERR(r, "AirbrakeController: %s is an output; it cannot be set", NAMES[vr]);
        return RK_ERROR;
    }
    if (is_parameter(vr)) {
        if (initialized) return fixed_refused(r, vr, num);
        if (!isfinite(value)) {
            LOG_ERR(r, "AirbrakeController parameters: %s = %s must be a finite number", NAMES[vr], num);
            return RK_ERROR;
        }
        if (vr == VR_target_apogee) p->target_apogee = value;
        else if (vr == VR_sampling_rate) p->sampling_rate = value;
        else if (vr == VR_max_rate) p->max_rate = value;
        else if (vr == VR_sensor_noise) p->sensor_noise = value;
        else p->sensor_delay = value;
        return RK_OK;
    }
    if (!isfinite(value)) {
        LOG_ERR(r, "AirbrakeController: input %s = %s refused: an input must be finite", NAMES[vr], num);
        return RK_ERROR;
    }
    if (vr == VR_altitude) r->s.altitude_m = value;
    else r->s.vertical_velocity_m_s = value;
    return RK_OK;
}

int model_set_integer(void *m, unsigned vr, int value, int initialized) {
    Ctl *r = (Ctl *)m;
    char num[32];
    if (!is_integer(vr)) return wrong_type(r, vr, "Integer");
    if (is_output(vr)) {
        LOG_ERR(r, "AirbrakeController: %s is an output; it cannot be set", NAMES[vr]);
        return RK_ERROR;
    }
    snprintf(num, sizeof num, "%d", value);
    if (initialized) return fixed_refused(r, vr, num);
    r->s.par.seed = value;
    return RK_OK;
}

int model_set_boolean(void *m, unsigned vr, int value, int initialized) {
    Ctl *r = (Ctl *)m;
    if (!is_boolean(vr)) return wrong_type(r, vr, "Boolean");
    if (is_output(vr)) {
        LOG_ERR(r, "AirbrakeController: %s is an output; it cannot be set", NAMES[vr]);
        return RK_ERROR;
    }
    if (initialized) return fixed_refused(r, vr, value ? "true" : "false");
    r->s.par.deploy_after_burnout = value != 0;
    return RK_OK;
}

int model_set_string(void *m, unsigned vr, const char *value, int initialized) {
    (void)value;
    (void)initialized;
    return wrong_type((Ctl *)m, vr, "String");
}

size_t model_state_size(void *m) {
    (void)m;
    return sizeof(State);
}

int model_get_state(void *m, void *buffer) {
    memcpy(buffer, &((Ctl *)m)->s, sizeof(State));
    return RK_OK;
}

/* A controller state is complete (parameters included): restored whole, its pointers set to this
 * instance's; bytes no state of this model can hold are refused. */
int model_set_state(void *m, const void *buffer) {
    Ctl *r = (Ctl *)m;
    State s;
    const RkBrakeCtl *c = &s.c;
    int ok;
    memcpy(&s, buffer, sizeof s);
    ok = (s.initialized == 0 || s.initialized == 1) && (s.me == 0 || s.me == 1) && isfinite(s.altitude_m)
         && isfinite(s.vertical_velocity_m_s) && isfinite(s.start_time_s) && isfinite(s.time_s);
    if (ok && s.initialized)
        ok = (c->kind == RK_BRAKE_SCHEDULE || c->kind == RK_BRAKE_APOGEE) && c->cap >= 1 && c->cap <= MAX_RING
             && c->n >= 0 && c->n <= c->cap && c->head >= 0 && c->head < c->cap && c->nsch >= 0
             && c->nsch <= r->nsch && c->rate > 0.0 && c->level >= 0.0 && c->level <= 1.0 && c->k >= 0;
    if (!ok) {
        LOG_ERR(r, "AirbrakeController: the FMU state's bytes are not an AirbrakeController state (a value out of "
                   "range)");
        return RK_ERROR;
    }
    r->s = s;
    if (s.initialized) fix(r);
    return RK_OK;
}

/* ---- Model Exchange (model.h) ----
 * No continuous states, no event indicators: the controller is sampled, at time events on its
 * instants (next_event_time), from the inputs at that time; its outputs change only there. */

size_t model_n_states(void *m) { (void)m; return 0; }
size_t model_n_indicators(void *m) { (void)m; return 0; }

int model_me_begin(void *m) {
    Ctl *r = (Ctl *)m;
    r->s.me = 1;
    r->s.time_s = r->s.start_time_s;
    return RK_OK;
}

int model_me_set_time(void *m, double t) {
    ((Ctl *)m)->s.time_s = t;
    return RK_OK;
}

int model_me_get_states(void *m, double *x) { (void)m; (void)x; return RK_OK; }
int model_me_set_states(void *m, const double *x) { (void)m; (void)x; return RK_OK; }
int model_me_nominals(void *m, double *x) { (void)m; (void)x; return RK_OK; }
int model_me_derivatives(void *m, double *dx) { (void)m; (void)dx; return RK_OK; }
int model_me_indicators(void *m, double *z) { (void)m; (void)z; return RK_OK; }

int model_me_event_update(void *m, RkEventInfo *info) {
    Ctl *r = (Ctl *)m;
    double next;
    memset(info, 0, sizeof *info);
    if (r->s.initialized) sample(r, r->s.time_s);
    next = model_cs_next_event_time(m);
    if (isfinite(next)) {
        info->next_event_time_defined = 1;
        info->next_event_time = next;
    }
    info->values_changed = 1;
    return RK_OK;
}

int model_me_step_completed(void *m, int *enter_event_mode, int *terminate) {
    (void)m;
    *enter_event_mode = 0;
    *terminate = 0;
    return RK_OK;
}
