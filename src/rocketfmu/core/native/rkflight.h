/*
 * The flight stepper in plain C99: core/stepper.py's FlightStepper (stage schedule, the pad hold,
 * the rail and the thesis' critical-velocity hold, apogee, landing, a watched altitude, rk45's step
 * control) over the physics of rkcore.c, statement for statement with the library's compiled path
 * (FlightStepper.advance with run_plain), so a native FMU flies the library's numbers.
 *
 * No I/O, no allocation in the stepping functions, no global state: a model is read-only data, a
 * flight holds the settings and derived tables, a state is plain bytes (FMU get/set state copies it).
 */
#ifndef RKFLIGHT_H
#define RKFLIGHT_H

#include "rkcore.h"

/* core/model.py Segment.kind */
enum { RK_SEG_BURN = 0, RK_SEG_COAST = 1, RK_SEG_WAIT = 2, RK_SEG_FINAL = 3 };

/* core/stepper.py EventKind, in its order */
enum {
    RK_EV_IGNITION = 0, RK_EV_LIFTOFF, RK_EV_RAIL_EXIT, RK_EV_HOLD_END, RK_EV_BURNOUT, RK_EV_SEPARATION,
    RK_EV_APOGEE, RK_EV_LANDING, RK_EV_NO_LIFTOFF, RK_EV_ALTITUDE_TRIGGER, RK_EV_DROGUE, RK_EV_MAIN, RK_EV_COUNT
};
extern const char *const rk_event_names[RK_EV_COUNT];

/* core/stepper.py Phase */
enum { RK_PHASE_PAD = 0, RK_PHASE_RAIL, RK_PHASE_POWERED, RK_PHASE_COAST, RK_PHASE_DESCENT, RK_PHASE_LANDED };

/* One span of the stage schedule (core/model.py Segment); times s, area m^2, masses kg */
typedef struct {
    int kind, stage, drag, nstart;
    int start_events[4];
    double t_start, t_end, area, mass_start, t_ig, ppi;
    int nm, nk;
    const double *mt, *mf, *knots; /* thrust curve (s since ignition, N); interior knots (absolute s) */
} RkSegment;

/* A drag table as Params carries it: Cd(Mach) (nz = 0) or Cd(Mach, altitude AGL) rows */
typedef struct {
    int nm, nz;
    const double *mach, *alt, *cd;
} RkDragTable;

/* The day's air (core/atmosphere.py AtmosphereTable): row i at z0 + i dz m above MSL */
typedef struct {
    int n;
    double z0, dz, ratio;
    const double *rho, *a, *temp, *pres, *we, *wn; /* kg/m^3, m/s, K, Pa, m/s east, m/s north */
} RkAirTable;

/* A rocket as the library's FlightModel holds it, before the launch settings a host may change */
typedef struct {
    RkConst k;
    int nseg, ndrag, has_air, drag_on, const_g, thrust_air;
    const RkSegment *seg;
    const RkDragTable *drag;
    RkAirTable air;
    double angle_deg, heading_deg, rail_length_m, structure_length_m, site_m, cd_scale, thrust_scale;
    double wind_along, wind_east, wind_north; /* the rocket file's constant wind, m/s */
    double rod_radius_m, rod_modulus_pa, liftoff_mass_kg; /* launch-rod deflection (rod_radius NaN: none) */
    /* FlightModel.attitude (has_att 0: none, the point mass): Attitude.params(), as RkParams' att_*
     * (rkcore.h); the flight's state then has RK_NSA components */
    int has_att, att_n;
    const double *att_mach, *att_s0, *att_s1, *att_s2;
    double att_aref, att_md, att_m1d, att_jd, att_xp, att_kp;
    /* FlightModel.airbrakes (has_brake 0: none): AirbrakeDrag's level knots, Mach knots, Cd rows
     * (level-major, brake_nl * brake_nm), its reference area m^2, override (1: replaces the
     * rocket's drag while open); the level flown is RkInputs.brake */
    int has_brake, brake_nl, brake_nm, brake_override;
    const double *brake_levels, *brake_mach, *brake_cd;
    double brake_area;
} RkModel;

/* Host inputs (core/stepper.py Inputs): wind along +x, drag area, wind east, wind north (m/s, m^2),
 * the air brakes' deployment level (0 closed .. 1 open; used when the model has air brakes) */
typedef struct {
    double wind, cda, east, north, brake;
} RkInputs;

/* A flight: a model with its settings (frame 0 xy / 1 pp, method 0 euler / 1 rk4 / 2 rk45) and the
 * derived launch geometry.  awx, awc: room for the plane wind columns (model air n doubles each). */
typedef struct {
    const RkModel *m;
    int frame, method, ns; /* ns: the state's length, RK_NS, or RK_NSA for a model with attitude */
    double dt, rtol, atol; /* dt <= 0: none (rk45 unbounded) */
    double launch_angle_rad, heading_rad, rail_len, cd_scale, thrust_scale;
    double wind_along, wind_east, wind_north; /* the constant wind, m/s: the model's unless changed */
    double c0, s0, hs, hc;
    double *awx, *awc;
} RkFlight;

/* core/stepper.py FlightState, as plain data; cached: k1, fr are valid for cache_in.  y and k1 have
 * the flight's ns components (RK_NS for the point mass), fr RK_NFP forces (RK_NF with attitude). */
typedef struct {
    double t, y[RK_NSA];
    int segment, on_rail, moved, past_apogee, landed, lifted_off, cached;
    double max_alt, h_next, k1[RK_NSA], fr[RK_NF];
    RkInputs cache_in;
    /* the plain steps' hint for the step step() takes next (rkcore.h RkRunState) */
    int hint;
    double hint_from, hint_cap, hint_h, hint_hacc, hint_hn, hint_y[RK_NSA], hint_k[RK_NSA], hint_fr[RK_NF];
} RkState;

/* core/stepper.py FlightEvent (SI) */
typedef struct {
    int kind, stage;
    double t, x, h, vx, vy, m, c, vc, east, north;
} RkEvent;

/* core/stepper.py Outputs, plus the air at the rocket (K, Pa) */
typedef struct {
    double t, x, h, vx, vy, speed, angle, m, thrust, cd, mach, q, acc;
    int stage, phase;
    double c, vc, east, north, v_east, v_north, v_up, specific_force, temperature, pressure;
} RkOutputs;

#define RK_MAX_EVENTS_PER_STEP 8

/* deflected launch angle, deg (core/model.py deflected_launch_angle_deg); NaN when negative */
double rk_deflected_angle_deg(double angle_deg, double mass_kg, double rod_m, double radius_m, double modulus_pa,
                              double g0, double *delta_deg);

/* Set up a flight: angles in rad; fills the derived fields (awx/awc must have room for m->air.n). */
void rk_flight_setup(RkFlight *f, const RkModel *m, int frame, int method, double dt, double rtol, double atol,
                     double launch_angle_rad, double heading_rad, double rail_len, double cd_scale,
                     double thrust_scale);

/* FlightStepper.start: the initial state and the events at t = 0 (returns their number) */
int rk_start(const RkFlight *f, RkState *st, RkEvent *ev);

/* FlightStepper.advance: step until t_target (s) or landing; watch: NaN or an altitude AGL (m).
 * Events go to ev (room for cap), their number to *nev (events past cap are counted, not stored).
 * Returns 0, or -1 on an rk45 step-size underflow (the state stays at the last good step). */
int rk_advance(const RkFlight *f, RkState *st, double t_target, const RkInputs *in, double watch, RkEvent *ev,
               int cap, int *nev);

/* FlightStepper.outputs with the air at the rocket (core.model.air_at) */
void rk_outputs(const RkFlight *f, const RkState *st, const RkInputs *in, RkOutputs *o);

/* simulate()'s flight without a trajectory: the events it records and the running maxima its
 * summary takes from the arrays (rkcore.h RkRowStats), and the last state */
#define RK_SIM_MAX_EVENTS 64
typedef struct {
    int n_events;
    RkEvent events[RK_SIM_MAX_EVENTS];
    RkRowStats stats;
    RkState last;
} RkSimResult;

/* simulate(model, settings, recovery=..., wind...).  recovery: NULL (no parachutes) or the five
 * RecoverySettings numbers (rkrecovery.h order); wind: the constant wind inputs (cda ignored);
 * t_max: settings.max_time_s.  0, or -1 on an rk45 step-size underflow. */
int rk_simulate(const RkFlight *f, const double *recovery, const RkInputs *wind, double t_max, RkSimResult *r);

/* the speed of an event's state, m/s (FlightEvent.speed_m_s) */
double rk_event_speed(const RkEvent *e);

/* ---- For a Model Exchange model (fmu/native/rocket_model.c): the stepper's own pieces, so a host's
 * integrator sees the same equations, parameters, mass jumps and events.  Wrappers only: the
 * functions above do not use them. ---- */

/* core/model.py make_params: the equations' parameters of segment seg_i, on the rail or not */
void rk_flight_params(const RkFlight *f, int seg_i, int on_rail, const RkInputs *in, RkParams *p);

/* FlightStepper._transition: to the next segment (the mass jumps to its mass_start), its start
 * events, NO_LIFTOFF (landed, not lifted off) when a burn ends with the rocket still on the pad.
 * Call only when st->segment + 1 < f->m->nseg. */
void rk_next_segment(const RkFlight *f, RkState *st, const RkInputs *in, RkEvent *ev, int cap, int *nev);

/* FlightStepper._event: an event of kind at the state */
void rk_state_event(const RkFlight *f, int kind, const RkState *st, RkEvent *e);

#endif
