/* The cost of one compiled RK4 step of the planar point-mass rocket (bench/native/run.py).
 *
 * State (SI): u, v horizontal and vertical velocity (m/s), x, y position (m), m mass (kg).
 * Forces: constant gravity g0; thrust along the velocity (along the launch rail at rest) for the
 * first 3 s, burning propellant at a constant rate; quadratic drag 0.5 rho |V|^2 Cd A against the
 * velocity, rho from the US Standard Atmosphere 1976 troposphere (T = 288.15 K - 6.5 K/km * h,
 * rho = 1.225 kg/m^3 * (T / 288.15 K)^(g0 M / (R L) - 1) with exponent 4.25588).
 *
 * One 0.01 s step per call through a function pointer (volatile, so the compiler cannot inline
 * the step into the timing loop).  Prints rk4_step_seconds=<median seconds per step> over 7 runs.
 *
 *   cc -std=c99 -O2 -ffp-contract=off rk4_ref.c -lm && ./a.out [steps_per_run] */
#ifndef _WIN32
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#endif
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef _WIN32
#include <windows.h>
#else
#include <time.h>
#endif

#define G0 9.80665          /* m/s^2 */
#define CD 0.45             /* drag coefficient (-) */
#define AREA 0.0081         /* reference area (m^2): 0.1016 m diameter */
#define THRUST 1500.0       /* N */
#define BURN 3.0            /* s */
#define M0 20.0             /* launch mass (kg) */
#define MPROP 5.0           /* propellant (kg) */
#define RAIL_ANGLE 1.4835298641951802 /* 85 degrees from horizontal (rad) */
#define DT 0.01             /* s */

typedef struct { double s[5]; double t; } State; /* u, v, x, y, m; t (s) */

static double density(double h)
{
    double T = 288.15 - 0.0065 * (h > 0 ? (h < 11000 ? h : 11000) : 0);
    return 1.225 * pow(T / 288.15, 4.25588);
}

static void deriv(double t, const double *s, double *d)
{
    double u = s[0], v = s[1], m = s[4];
    double V = sqrt(u * u + v * v);
    double ex = V > 1e-9 ? u / V : cos(RAIL_ANGLE), ey = V > 1e-9 ? v / V : sin(RAIL_ANGLE);
    double thrust = t < BURN ? THRUST : 0.0;
    double drag = 0.5 * density(s[3]) * V * V * CD * AREA;
    d[0] = (thrust - drag) * ex / m;
    d[1] = (thrust - drag) * ey / m - G0;
    d[2] = u;
    d[3] = v;
    d[4] = t < BURN ? -MPROP / BURN : 0.0;
}

static void rk4_step(State *st)
{
    double k1[5], k2[5], k3[5], k4[5], y[5];
    int i;
    deriv(st->t, st->s, k1);
    for (i = 0; i < 5; i++) y[i] = st->s[i] + 0.5 * DT * k1[i];
    deriv(st->t + 0.5 * DT, y, k2);
    for (i = 0; i < 5; i++) y[i] = st->s[i] + 0.5 * DT * k2[i];
    deriv(st->t + 0.5 * DT, y, k3);
    for (i = 0; i < 5; i++) y[i] = st->s[i] + DT * k3[i];
    deriv(st->t + DT, y, k4);
    for (i = 0; i < 5; i++) st->s[i] += DT / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    st->t += DT;
}

static void (*volatile step_fn)(State *) = rk4_step;

static double now_s(void)
{
#ifdef _WIN32
    LARGE_INTEGER c, f;
    QueryPerformanceCounter(&c);
    QueryPerformanceFrequency(&f);
    return (double)c.QuadPart / (double)f.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
#endif
}

static void launch(State *st)
{
    memset(st, 0, sizeof *st);
    st->s[4] = M0;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    long steps = argc > 1 ? atol(argv[1]) : 200000, k;
    double runs[7], apogee = 0;
    int r;
    State st;
    if (steps < 1) { fprintf(stderr, "rk4_ref: steps_per_run must be >= 1\n"); return 2; }
    for (r = 0; r < 7; r++) {
        double t0;
        launch(&st);
        t0 = now_s();
        for (k = 0; k < steps; k++) {
            step_fn(&st);
            if (st.s[3] < 0) launch(&st); /* landed: launch again, so every step is a flight step */
        }
        runs[r] = (now_s() - t0) / (double)steps;
        if (st.s[3] > apogee) apogee = st.s[3];
    }
    /* One flight to apogee as a sanity figure (and so the state is used). */
    launch(&st);
    while (st.s[1] > 0 || st.t < 1) step_fn(&st);
    qsort(runs, 7, sizeof runs[0], cmp);
    printf("apogee_m=%.6f apogee_time_s=%.2f\n", st.s[3], st.t);
    printf("rk4_step_seconds=%.6e\n", runs[3]);
    return apogee < 0 ? 1 : 0;
}
