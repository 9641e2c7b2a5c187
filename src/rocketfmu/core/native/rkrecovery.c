/* The parachute logic in plain C99: see rkrecovery.h. */
#include "rkrecovery.h"

#ifdef __clang__
#pragma STDC FP_CONTRACT OFF
#endif

static RkOpt some(double v)
{
    RkOpt o;
    o.v = v;
    o.set = 1;
    o.pad_ = 0;
    return o;
}

void rk_recovery_update(const double par[RK_N_RECOVERY], RkRecoveryState *st, double t, double altitude_m,
                        double vertical_velocity_m_s)
{
    RkOpt apogee = st->apogee_time_s, main_trigger = st->main_trigger_time_s, drogue = st->drogue_time_s,
          main = st->main_time_s;
    double vy = vertical_velocity_m_s;
    if (!apogee.set && st->vy_prev.set && st->vy_prev.v > 0.0 && 0.0 >= vy) {
        double frac, span, offset;
        frac = (st->vy_prev.v != vy) ? st->vy_prev.v / (st->vy_prev.v - vy) : 1.0;
        /* s.t_prev + frac * (t - s.t_prev), one rounding per operation as in Python */
        span = t - st->t_prev.v;
        offset = frac * span;
        apogee = some(st->t_prev.v + offset);
    }
    if (apogee.set) {
        if (!drogue.set && par[RK_DROGUE_CD_AREA] > 0.0
            && t >= apogee.v + par[RK_DROGUE_DELAY] - RK_DUE_TOLERANCE_S)
            drogue = some(t);
        if (!main_trigger.set && altitude_m < par[RK_MAIN_ALTITUDE]) main_trigger = some(t);
        if (!main.set && par[RK_MAIN_CD_AREA] > 0.0 && main_trigger.set
            && t >= main_trigger.v + par[RK_MAIN_DELAY] - RK_DUE_TOLERANCE_S)
            main = some(t);
    }
    st->t_prev = some(t);
    st->vy_prev = some(vy);
    st->apogee_time_s = apogee;
    st->main_trigger_time_s = main_trigger;
    st->drogue_time_s = drogue;
    st->main_time_s = main;
}

double rk_recovery_cd_area(const double par[RK_N_RECOVERY], const RkRecoveryState *st)
{
    double area = 0.0;
    if (st->drogue_time_s.set) area += par[RK_DROGUE_CD_AREA];
    if (st->main_time_s.set) area += par[RK_MAIN_CD_AREA];
    return area;
}
