/*
 * The flight model's physics in plain C99 (no Python API): the force function, the frame
 * derivatives, the Runge-Kutta tableau step, rk45's error norm, the state events and their exact
 * location, and runs of plain steps.  core/model.py, core/integrators.py and core/stepper.py are
 * the reference and the documentation; this file follows them statement for statement, so the
 * results agree to rounding (tests/unit/test_kernel.py, tests/fmu/test_native_*.py).
 *
 * Two fronts build it: the CPython extension core/_kernel.c (the library's compiled kernel) and the
 * native FMU (fmu/native/).  Constants and Butcher tableaux are not written here: the Python modules
 * hand them over (the extension at import, the FMU through its resources), so they have one source.
 */
#ifndef RKCORE_H
#define RKCORE_H

/* state components (core/model.py N_STATE): 5 planar, then the cross-range pair (the point mass;
 * the native FMU's Model Exchange exposes these 7) */
#define RK_NS 7
/* state components with attitude (core/model.py N_STATE_ATTITUDE): the 7, then the axis (3, a unit
 * vector in the launch axes) and its angular velocity (3, rad/s); the arrays' size */
#define RK_NSA 13
/* forces (core/model.py forces): ax, ay, mdot, thrust, cd, mach, q, ac; with attitude two more, the
 * angle of attack (rad) and the airspeed (m/s); the arrays' size */
#define RK_NFP 8
#define RK_NF 10
#define RK_MAXS 8

typedef struct {
    int s, fsal, has_e, set;
    double a[RK_MAXS][RK_MAXS], b[RK_MAXS], c[RK_MAXS], e[RK_MAXS + 1];
    /* the nonzero coefficients' indices, ascending (rk_tableau_prepare): the step sums over them
     * alone, in the order of the full sums, so the results are the same to the bit */
    int na[RK_MAXS], ai[RK_MAXS][RK_MAXS], nb, bi[RK_MAXS], ne, ei[RK_MAXS + 1];
} RkTableau;

/* A table of nm Mach knots dm and nz rows at dz (rows concatenated in dc) at (mach, h): linear in
 * Mach within the two rows about h, then linear in h, held past the ends (core/model.py _cd_rows;
 * the air brakes' table with its levels as the rows) */
double rk_cd_table(const double *dm, int nm, const double *dc, const double *dz, int nz, double mach, double h);

/* Fill a tableau's index lists once its coefficients are set (every front calls it). */
void rk_tableau_prepare(RkTableau *tb);

/* Constants of core/atmosphere.py and core/model.py, the US 1976 layers, the four tableaux
 * (core/integrators.py: 0 euler, 1 rk4, 2 rk45). */
typedef struct {
    double G0, RE, R0, T0, INV_T0, P0_RHO, A_K, TROPO_EXP, G_OVER_R, RHO_K, V_HOLD;
    int nlayers;
    double lhb[16], llb[16], ltb[16], lpb[16], lexpo[16];
    RkTableau tab[4];
} RkConst;

/* core.model.Params: everything the equations of motion need over one smooth span.  The arrays are
 * borrowed (owned by the front).  ns: the state's length, RK_NS (the point mass) or RK_NSA (with
 * attitude: rk_deriv then gives RK_NF forces).  has_att: Params.att is set (the axis turns: off the
 * rail, no parachute open); then att_* hold Attitude.params(): the Mach knots and the sums S0, S1,
 * S2 on them (att_n of each), A_ref m^2, m_dry kg, m_dry x_dry kg m, J_dry kg m^2 (the dry mass'
 * second moment about the nose tip), x_prop m, k_prop + x_prop^2 m^2. */
typedef struct {
    const RkConst *k;
    int ns, has_att, att_n;
    const double *att_mach, *att_s0, *att_s1, *att_s2;
    double att_aref, att_md, att_m1d, att_jd, att_xp, att_kp;
    int on_rail, nm, nd, const_g, drag_on, na, thrust_air, nz;
    const double *mt, *mf, *dm, *dc, *dz; /* dz: altitudes (m AGL) of 2-D Cd rows, nz of them (0: 1-D) */
    double t_ig, thrust_scale, ppi, cd_scale, area, cda, wind, site, c0, s0, windc;
    /* atmosphere table (FlightModel.plane_atmosphere), na = 0 without one */
    double az0, ainv, alast, aratio;
    const double *arho, *aa, *awx, *awc;
    /* the air brakes (Params.brake; core/model.py _aero): has_brake 0 when closed or absent (every
     * front that fills these params sets it), else the Cd table's nbl deployment levels bl, nbm Mach
     * knots bm and rows bc (nbl * nbm, row k at level bl[k]), the area it refers to (m^2), override
     * (1: the brakes' drag area replaces the rocket's, 0: adds to it) and the level flown (> 0) */
    int has_brake, nbl, nbm, brake_override;
    const double *bl, *bm, *bc;
    double brake_area, brake_level;
} RkParams;

/* state events (core/stepper.py _g_liftoff, _g_rail, _vy, _altitude, g_watch, _g_leave) */
enum { RK_G_LIFTOFF = 0, RK_G_RAIL = 1, RK_G_APOGEE = 2, RK_G_LANDING = 3, RK_G_WATCH = 4, RK_G_LEAVE = 5 };

typedef struct {
    int kind, frame;
    double rail_len, ls, watch;
} RkEventSpec;

/* US 1976 density (kg/m^3) and sound speed (m/s) at z m above MSL (atmosphere.density_and_sound_speed) */
void rk_atmosphere(const RkConst *k, double z, double *rho, double *a);
/* US 1976 temperature (K) and pressure (Pa) at z m above MSL (atmosphere.temperature_pressure) */
void rk_temperature_pressure(const RkConst *k, double z, double *t, double *p);
int rk_bisect_right(const double *xs, int n, double x);

/* core/model.py forces: out = ax, ay, mdot, thrust, cd, mach, q, ac */
void rk_forces(const RkParams *p, double t, double m, double vx, double vy, double vc, double h, double *out);
/* core/model.py forces_attitude (p->has_att set): out = forces' 8, the angle of attack (rad), the
 * airspeed (m/s), dw/dt (3, rad/s^2); n = (nx, ny, nc) the axis, w = (wx, wy, wc) rad/s */
void rk_forces_attitude(const RkParams *p, double t, double m, double vx, double vy, double vc, double h,
                        double nx, double ny, double nc, double wx, double wy, double wc, double *out);
/* frame 0 = xy, 1 = pp: dy = d/dt y (p->ns components), fr = the forces (RK_NFP, with attitude RK_NF) */
void rk_deriv(const RkParams *p, int frame, double t, const double *y, double *dy, double *fr);
/* core/model.py motor_thrust, N */
double rk_motor_thrust(const RkParams *p, double t);

/* One step of tableau tb from (t, y) with k[0] = k1 filled in (core/integrators.py step; p->ns
 * components) */
void rk_step(const RkParams *p, const RkTableau *tb, int frame, double t, const double *y, double h,
             double k[RK_MAXS + 1][RK_NSA], double *yn, double *fr, double *err);
/* stepper._error_norm of an ns-component state (RK_NS or RK_NSA) */
double rk_error_norm(int frame, int ns, const double *y, const double *yn, const double *err, double rtol,
                     double atol);

double rk_g_event(const RkParams *p, const RkEventSpec *ev, double t, const double *y);

/* stepper._locate: the first step length in (0, h] where event ev has left g0's side; the state
 * there in yb.  y, k1: the step's start and derivative; yn, kn: its end. */
double rk_locate(const RkParams *p, const RkTableau *tb, const RkEventSpec *ev, int frame, double t,
                 const double *y, double h, const double *k1, double g0, double g1, const double *yn,
                 const double *kn, double *yb);

/* Running maxima over trajectory rows, as simulate()'s summary takes them from its arrays:
 * speed (m/s), Mach, dynamic pressure (Pa), altitude (m AGL), and the acceleration magnitude
 * (m/s^2) up to and including the first parachute's opening (open_t, NaN before it) and after.
 * With attitude (ns 13: the rows' forces end with the angle of attack, rad, and the airspeed, m/s)
 * the largest angle of attack from rail exit to apogee at airspeeds >= RK_AOA_MIN_AIRSPEED, with
 * its time and altitude (flight/simulate.py _max_aoa): the caller reports the two events
 * (rk_row_stats_event); a row at the rail exit's time, recorded before its event, counts. */
#define RK_AOA_MIN_AIRSPEED 20.0 /* m/s: flight/simulate.py AOA_MIN_AIRSPEED_M_S */
typedef struct {
    double open_t, max_speed, max_mach, max_q, max_alt, acc_before, acc_after;
    long n_rows, n_after;
    int ns;
    double rail_t, apo_t, max_aoa, aoa_t, aoa_h, last_t, last_aoa, last_va, last_h;
} RkRowStats;

/* ns: the state's length (7, or 13 with attitude) */
void rk_row_stats_init(RkRowStats *s);
/* one trajectory row: time t (s), state y of the frame (0 xy, 1 pp), its forces fr */
void rk_row_stats(RkRowStats *s, int frame, double t, const double *y, const double *fr);
/* the first rail exit (apogee 0) or apogee (apogee 1) of the flight, at t s */
void rk_row_stats_event(RkRowStats *s, int apogee, double t);

/* The input and output of rk_run (FlightStepper.run_plain): see rkcore.c. */
typedef struct {
    int method, frame, moved, past, seg_i, n_max, nk;
    double seg_end, t_limit, t_stop, dt, rtol, atol, watch, rail_len, ls;
    const double *knots;
    double *rows;   /* NULL, or room for n_max rows of RK_ROW_LEN(p->ns) numbers */
    RkRowStats *stats; /* NULL, or the maxima each step's row updates */
} RkRunArgs;

/* A trajectory row (stepper.ROW_FIELDS, ROW_FIELDS_ATTITUDE): t, y (ns), forces (RK_NFP, with
 * attitude RK_NF), segment, on_rail, moved, past_apogee, landed, lifted_off: 22 or 30 numbers */
#define RK_NF_OF(ns) ((ns) == RK_NS ? RK_NFP : RK_NF)
#define RK_ROW_LEN(ns) (1 + (ns) + RK_NF_OF(ns) + 6)
#define RK_ROW 22
#define RK_ROW_MAX (1 + RK_NSA + RK_NF + 6)

typedef struct {
    double t, y[RK_NSA], max_alt, h_next, k1[RK_NSA], fr[RK_NF];
    /* hint: 1 when the run stopped before a step that step() must take (an event inside it) after
     * rk45 had accepted a try of it from (t, h_next = hint_from, up to hint_cap): that try's proposal hint_h, its
     * step hint_hacc, the proposal after it hint_hn, its end state, derivative and forces.  step()
     * (and a run from the same state) takes them instead of trying again: the same arithmetic's
     * results, bit for bit.  Set hint 0 on entry. */
    int hint;
    double hint_from, hint_cap, hint_h, hint_hacc, hint_hn, hint_y[RK_NSA], hint_k[RK_NSA], hint_fr[RK_NF];
} RkRunState;

/* Plain steps in a loop from st (updated in place); returns their number (0: none taken). */
int rk_run(const RkParams *p, const RkRunArgs *a, RkRunState *st);

#endif
