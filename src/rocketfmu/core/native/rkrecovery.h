/*
 * The parachute logic in plain C99: rocketfmu.flight.recovery's update() and deployed_cd_area(),
 * statement for statement (drogue after apogee, main below an altitude; it sees only altitude and
 * vertical velocity samples).  The native Recovery FMU runs it; plain data, no I/O.
 */
#ifndef RKRECOVERY_H
#define RKRECOVERY_H

#include <stdint.h>

/* rocketfmu.flight.recovery.DUE_TOLERANCE_S: a deployment is due at a sample this close (s)
 * before its time. */
#define RK_DUE_TOLERANCE_S 1e-12

/* RecoverySettings, in its field order: m2, s, m2, m AGL, s */
enum { RK_DROGUE_CD_AREA, RK_DROGUE_DELAY, RK_MAIN_CD_AREA, RK_MAIN_ALTITUDE, RK_MAIN_DELAY, RK_N_RECOVERY };

/* An optional time (Python's float | None). */
typedef struct {
    double v;
    int32_t set, pad_;
} RkOpt;

/* RecoveryState: what the logic has seen (s, m/s) */
typedef struct {
    RkOpt t_prev, vy_prev, apogee_time_s, main_trigger_time_s, drogue_time_s, main_time_s;
} RkRecoveryState;

/* recovery.update: one sample at time t (s) */
void rk_recovery_update(const double par[RK_N_RECOVERY], RkRecoveryState *st, double t, double altitude_m,
                        double vertical_velocity_m_s);

/* recovery.deployed_cd_area: the open parachutes' drag area, m^2 */
double rk_recovery_cd_area(const double par[RK_N_RECOVERY], const RkRecoveryState *st);

#endif
