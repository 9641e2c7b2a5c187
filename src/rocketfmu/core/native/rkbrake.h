/*
 * The built-in air-brake controller's apogee predictor in plain C99 (flight/airbrakes.py
 * ApogeeController.predict_apogee_m and level_for, statement for statement): a vertical coast with
 * quadratic drag in closed form, layer by layer, and the level whose predicted apogee meets a target.
 * The library's compiled kernel calls it at each sample (core/_kernel.c); no I/O, no allocation.
 */
#ifndef RKBRAKE_H
#define RKBRAKE_H

#include "rkflight.h"

/* What the predictor knows of its rocket: the model's air, gravity law and site, the mass (kg),
 * area (m^2) and drag table of its last segment (the coast after the last burnout), Cd scale, the
 * brakes' table; layer_m: the closed form's layer thickness (m). */
typedef struct {
    const RkModel *m;
    const RkDragTable *drag;
    double mass, area, cd_scale, layer_m;
} RkBrakePredictor;

/* Set up from a model with air brakes (m->has_brake), its segment of kind final (else the last). */
void rk_brake_predictor_setup(RkBrakePredictor *p, const RkModel *m, double layer_m);

/* The apogee (m AGL) of the coast from altitude h (m AGL) and vertical velocity v (m/s) with the
 * brakes held at level (0..1). */
double rk_brake_predict(const RkBrakePredictor *p, double h, double v, double level);

/* The level in [0, 1] whose predicted apogee meets target (m AGL) from (h, v): 0 when even closed
 * brakes fall short, 1 when even full brakes overshoot, else Illinois false position on a bracket
 * of [0, 1] (guess, the last sample's level, tried first: its side gives the bracket), to
 * level_tol or apogee_tol (m) of the target, at most max_iter trials.  *apogee_closed: the
 * prediction at level 0 (m); *evals: the predictions made. */
double rk_brake_level_for(const RkBrakePredictor *p, double h, double v, double target, double guess,
                          double level_tol, double apogee_tol, int max_iter, double *apogee_closed, int *evals);

/* ---- The sampled controller (flight/airbrakes.py SampledAirbrakeController with ScheduleController
 * or ApogeeController), statement for statement, so the kernel can fly it between its steps ---- */

/* The sensors' noise: splitmix64 (Steele, Lea and Flood, OOPSLA 2014) and Box-Muller, the same
 * numbers in Python (flight/airbrakes.py NoiseSource) and here */
double rk_noise_gauss(unsigned long long *state);

enum { RK_BRAKE_SCHEDULE = 0, RK_BRAKE_APOGEE = 1 };

typedef struct {
    int kind, deploy_after_burnout, nsch;
    double rate, period, step, burnout, tol; /* Hz, s, level per sample (inf: no limit), s, s */
    const double *sch_t, *sch_l;             /* the schedule (s from ignition, level), nsch points */
    double target, noise, delay;             /* m AGL, m, s */
    const RkBrakePredictor *pred;
    double level_tol, apogee_tol;
    int max_iter;
    /* the state */
    double level, vy_seen, last_alt, last_demand, reach_lo, reach_hi, reach_t;
    long long k;
    int retracted, has_last_alt, reach_set;
    unsigned long long rng;
    /* the readings (t s, altitude m, vertical velocity m/s): a ring of cap, n held, newest at head */
    double *rt, *rh, *rv;
    int cap, n, head;
} RkBrakeCtl;

/* One sampling instant's record: its time s (the state's), the level set, and, when the built-in
 * controller predicted (predicted = 1), the reading acted on (m, m/s), the level demanded and the
 * apogee predicted with the brakes closed (m) */
typedef struct {
    double t, level, h, v, demand, closed;
    int predicted;
} RkBrakeSample;

/* The readings ring needs this many entries for a delay (s) at a rate (Hz). */
int rk_brake_ring_size(double delay_s, double rate_hz);

/* The instant k's time, s (k / rate), and whether the controller samples at t (not retracted, an
 * instant due: t >= t_k - tol). */
double rk_brake_instant(const RkBrakeCtl *c, long long k);
int rk_brake_due(const RkBrakeCtl *c, double t);

/* One due instant from the state at t (altitude m AGL, vertical velocity m/s): the sensors read,
 * the demand (0 before burnout), the rate limit; k advances.  out: the record. */
void rk_brake_instant_sample(RkBrakeCtl *c, double t, double h, double v, RkBrakeSample *out);

/* SampledAirbrakeController.sample's apogee rule: apogee (an event, or the vertical velocity turning
 * negative after rising) retracts the brakes to 0 at once, for good.  Returns 1 when it retracted
 * now (out: its record), updating vy_seen either way. */
int rk_brake_apogee(RkBrakeCtl *c, double t, double v, int apogee_event, RkBrakeSample *out);

#endif
