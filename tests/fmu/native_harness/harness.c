/* Test harness: the C stepper (core/native/rkflight.c) driven like the RocketFMU's doStep loop,
 * callable through ctypes, so the tests compare it with the library step by step. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "rkflight.h"
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#include "rocket_data.h"
#include "model.h"

/* out: per communication step, t, x, altitude, east, north, speed, mass, v_east, v_north, v_up,
 * specific force, pressure, temperature (13 numbers); summary: apogee, apogee time, landing time,
 * landing speed, number of rows.  Returns 0, or -1 (error text in err). */
int fly(const char *path, int frame, int method, double dt, double rtol, double comm, double t_end,
        double wind_east, double wind_north, double cda, double *out, int max_rows, double *summary,
        char *err, int errlen)
{
    RkRocketData *d = rk_data_load(path, err, (size_t)errlen);
    RkFlight f;
    RkState st;
    RkInputs in;
    RkEvent ev[64];
    RkOutputs o;
    double *aw = NULL, t = 0.0, apogee_t = -1.0, land_t = -1.0, land_v = -1.0;
    int rows = 0, nev, i, step = 0;
    if (!d) return -1;
    aw = calloc(2 * (size_t)(d->model.has_air ? d->model.air.n : 1), sizeof(double));
    f.awx = aw;
    f.awc = aw + (d->model.has_air ? d->model.air.n : 1);
    rk_flight_setup(&f, &d->model, frame, method, dt, rtol, rtol, d->model.angle_deg * (M_PI / 180.0),
                    fmod(d->model.heading_deg, 360.0) * (M_PI / 180.0), d->model.rail_length_m, d->model.cd_scale,
                    d->model.thrust_scale);
    rk_start(&f, &st, NULL);
    in.wind = 0.0; in.cda = cda; in.east = wind_east; in.north = wind_north;
    while (t < t_end && rows < max_rows) {
        step++;
        t = step * comm;
        if (!st.landed) {
            if (rk_advance(&f, &st, t, &in, NAN, ev, 64, &nev) < 0) { strcpy(err, "underflow"); break; }
            for (i = 0; i < nev && i < 64; i++) {
                if (ev[i].kind == RK_EV_APOGEE) apogee_t = ev[i].t;
                if (ev[i].kind == RK_EV_LANDING) { land_t = ev[i].t; land_v = rk_event_speed(&ev[i]); }
            }
        }
        rk_outputs(&f, &st, &in, &o);
        {
            double *r = out + 13 * rows;
            r[0] = t; r[1] = o.x; r[2] = o.h; r[3] = o.east; r[4] = o.north; r[5] = o.speed; r[6] = o.m;
            r[7] = o.v_east; r[8] = o.v_north; r[9] = o.v_up; r[10] = o.specific_force; r[11] = o.pressure;
            r[12] = o.temperature;
        }
        rows++;
        if (st.landed) break;
    }
    summary[0] = st.max_alt; summary[1] = apogee_t; summary[2] = land_t; summary[3] = land_v; summary[4] = rows;
    free(aw);
    rk_data_free(d);
    return 0;
}

/* resources.c logs through rk_logf (the FMI API file defines it in an FMU): here, to stderr */
#include <stdarg.h>
#include <stdio.h>
void rk_logf(const RkLogger *lg, int status, const char *category, const char *fmt, ...)
{
    va_list ap;
    (void)lg;
    fprintf(stderr, "[%d %s] ", status, category);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}
