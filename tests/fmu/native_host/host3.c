/* A plain C99 FMI 3.0 co-simulation host for the tests and the benchmark (Linux: dlopen; Windows:
 * LoadLibraryExW), the FMI 3.0 twin of host.c's simulation mode (host_common.h holds what they share).
 *
 *   host3 DIR ID TOKEN [--start T0] [--stop T] [--step H] [--real VR=X ...] [--int VR=N ...]
 *         [--bool VR=0|1 ...] [--string VR=TEXT ...] [--out VR,VR,...] [--every N] [--repeat K]
 *         [--quiet] [--me]
 *
 * DIR is an unzipped FMU; the library is DIR/binaries/<arch>-<os>/ID.<so|dll|dylib> (FMI 3.0,
 * 2.5.1.4).  The instance is made by fmi3InstantiateCoSimulation with eventModeUsed and
 * earlyReturnAllowed false (plain fixed steps: what host.c does with FMI 2.0), resourcePath the
 * absolute path of DIR/resources with a trailing separator.  --real sets Float64, --int Int32,
 * --bool Boolean, --string String variables before initialization.  Prints a CSV (time, then the
 * --out Float64 VRs, read by one fmi3GetFloat64 call, %.17g) after initialization, every N steps
 * and at the end; the simulation ends at --stop or when fmi3DoStep says terminateSimulation.  The
 * FMU's log messages go to stderr.  Exit 0; 1 when the FMU answered fmi3Discard, fmi3Error or
 * fmi3Fatal; 2 for bad arguments or a library that does not load.  --repeat K runs the whole
 * simulation K times and prints `seconds_per_step=` of the fastest repetition's step loop
 * (fmi3DoStep + fmi3GetFloat64 of the --out VRs, every step) to stderr.
 *
 * --me: Model Exchange instead (fmi3InstantiateModelExchange), integrated by this host: classic
 * RK4 at the fixed step --step H (s) on the continuous states (fmi3SetTime, fmi3SetContinuousStates,
 * fmi3GetContinuousStateDerivatives per stage).  After each step the event indicators: on a change
 * of sign (or reaching 0) the step is bisected, each trial one RK4 step from the step's start, until
 * the crossing is bracketed within EVENT_TOL_S; the step ends at the bracket's right end.  A time
 * event (nextEventTime of fmi3UpdateDiscreteStates) ends the step at that time.  Each accepted step
 * is reported by fmi3CompletedIntegratorStep; after a state, time or step event: fmi3EnterEventMode,
 * fmi3UpdateDiscreteStates until it wants no further iteration, fmi3EnterContinuousTimeMode, the
 * states read again.  The simulation ends at --stop or at terminateSimulation; rows as above, one
 * per --every N integrator steps; --repeat times the loop per integrator step. */
#define HOST_NAME "host3"
#include "host_common.h"

#include "fmi3FunctionTypes.h"

#if defined(_WIN32)
#define PLATFORM_DIR "x86_64-windows"
#elif defined(__APPLE__) && defined(__aarch64__)
#define PLATFORM_DIR "aarch64-darwin"
#elif defined(__APPLE__)
#define PLATFORM_DIR "x86_64-darwin"
#else
#define PLATFORM_DIR "x86_64-linux"
#endif

#define FMI_FUNCTIONS(X) \
    X(GetVersion) X(InstantiateCoSimulation) X(FreeInstance) X(EnterInitializationMode) \
    X(ExitInitializationMode) X(Terminate) X(SetFloat64) X(SetInt32) X(SetBoolean) X(SetString) \
    X(GetFloat64) X(DoStep)

#define HOST_FN_TYPE(n) fmi3##n##TYPE
#define HOST_FN_PREFIX "fmi3"
HOST_FUNCTION_TABLE();

/* The Model Exchange functions: a second table, loaded with --me only (a Co-Simulation-only FMU
 * need not export them). */
#define FMI_ME_FUNCTIONS(X) \
    X(InstantiateModelExchange) X(GetNumberOfContinuousStates) X(GetNumberOfEventIndicators) \
    X(GetContinuousStates) X(SetContinuousStates) X(GetContinuousStateDerivatives) X(GetEventIndicators) \
    X(SetTime) X(EnterEventMode) X(UpdateDiscreteStates) X(EnterContinuousTimeMode) X(CompletedIntegratorStep)
#define HOST_ME_INDEX_(n) M_##n,
typedef struct { FMI_ME_FUNCTIONS(HOST_FIELD_) } FmiMe;
enum { FMI_ME_FUNCTIONS(HOST_ME_INDEX_) M_COUNT };
static const char *const me_fn_names[] = {FMI_ME_FUNCTIONS(HOST_NAME_)};

#define EVENT_TOL_S 1e-10       /* s: the width to which a state event's time is bracketed */
#define MAX_EVENT_ITERATIONS 1000 /* fmi3UpdateDiscreteStates calls per event before giving up */

static const char *status_name(int s)
{
    static const char *n[] = {"OK", "Warning", "Discard", "Error", "Fatal"};
    return s >= 0 && s <= 4 ? n[s] : "invalid";
}

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    if (quiet) return;
    fprintf(stderr, "[%s] %s: %s\n", status_name((int)status), category ? category : "(null)",
            message ? message : "(null)");
}

/* A failed call: say so, free the instance unless fmi3Fatal, exit 1.  fmi3Discard counts as a
 * failure: this host neither retries a step nor allows an early return. */
static void check_named(const Fmi *f, fmi3Instance c, const char *name, fmi3Status st)
{
    if (st == fmi3OK || st == fmi3Warning) return;
    fprintf(stderr, "host3: %s returned fmi3%s\n", name, status_name((int)st));
    if (st != fmi3Fatal && c) f->FreeInstance(c);
    exit(1);
}

static void check(const Fmi *f, fmi3Instance c, int fn, fmi3Status st) { check_named(f, c, fn_names[fn], st); }

/* The start values of the command line (before initialization) */
static void set_starts(const Fmi *f, fmi3Instance c, const Args *a)
{
    int i;
    for (i = 0; i < a->nreal; i++) check(f, c, F_SetFloat64, f->SetFloat64(c, &a->reals[i].vr, 1, &a->reals[i].x, 1));
    for (i = 0; i < a->nint; i++) {
        fmi3Int32 v = (fmi3Int32)a->ints[i].i;
        check(f, c, F_SetInt32, f->SetInt32(c, &a->ints[i].vr, 1, &v, 1));
    }
    for (i = 0; i < a->nbool; i++) {
        fmi3Boolean v = a->bools[i].i != 0;
        check(f, c, F_SetBoolean, f->SetBoolean(c, &a->bools[i].vr, 1, &v, 1));
    }
    for (i = 0; i < a->nstring; i++)
        check(f, c, F_SetString, f->SetString(c, &a->strings[i].vr, 1, &a->strings[i].s, 1));
}

static double run_once(const Fmi *f, const Args *a, int print)
{
    fmi3Instance c = f->InstantiateCoSimulation("instance", a->guid, a->uri, fmi3False, fmi3False, fmi3False,
                                                fmi3False, NULL, 0, NULL, logger, NULL);
    double *y = (double *)calloc((size_t)a->nout + 1, sizeof(double));
    double t0, elapsed, t = a->start;
    long long k, n, since = 0;
    int done = 0;
    if (!c) die(1, "fmi3InstantiateCoSimulation returned NULL");
    if (!y) die(2, "out of memory");
    set_starts(f, c, a);
    check(f, c, F_EnterInitializationMode, f->EnterInitializationMode(c, fmi3False, 0.0, a->start, fmi3True, a->stop));
    check(f, c, F_ExitInitializationMode, f->ExitInitializationMode(c));

    if (print) print_header(a);
    if (a->nout) check(f, c, F_GetFloat64, f->GetFloat64(c, a->out, (size_t)a->nout, y, (size_t)a->nout));
    if (print) print_row(a, t, y);
    n = step_count(a);
    t0 = now_s();
    for (k = 0; k < n && !done; k++) {
        double tk = a->start + (double)k * a->step, tn = step_end(a, k, n), last = tk;
        fmi3Boolean event = fmi3False, term = fmi3False, early = fmi3False;
        check(f, c, F_DoStep, f->DoStep(c, tk, tn - tk, fmi3True, &event, &term, &early, &last));
        t = tn;
        if (a->nout) check(f, c, F_GetFloat64, f->GetFloat64(c, a->out, (size_t)a->nout, y, (size_t)a->nout));
        since++;
        if (term) done = 1; /* the FMU has reached its end (the rocket: landed) */
        else if (a->every > 0 && since >= a->every && k + 1 < n && print) { print_row(a, t, y); since = 0; }
    }
    elapsed = now_s() - t0;
    if (print) print_row(a, t, y);
    check(f, c, F_Terminate, f->Terminate(c));
    f->FreeInstance(c);
    free(y);
    fflush(stdout);
    return k > 0 ? elapsed / (double)k : 0.0;
}

/* ------------------------------------------------------------------------------------------ */
/* Model Exchange (--me)                                                                       */

#define MCHECK(fn, call) check_named(f, c, me_fn_names[M_##fn], (call))

typedef struct {
    const Fmi *f;
    const FmiMe *m;
    fmi3Instance c;
    size_t nx, nz;
    double *k1, *k2, *k3, *k4, *tmp; /* RK4 stage derivatives and stage states (nx each) */
} Me;

/* The derivatives at (t, x) into dx */
static void me_derivatives(Me *e, double t, const double *x, double *dx)
{
    const Fmi *f = e->f;
    fmi3Instance c = e->c;
    MCHECK(SetTime, e->m->SetTime(c, t));
    MCHECK(SetContinuousStates, e->m->SetContinuousStates(c, x, e->nx));
    MCHECK(GetContinuousStateDerivatives, e->m->GetContinuousStateDerivatives(c, dx, e->nx));
}

/* One classic RK4 step of length h from (t, x): the states at t + h into xn */
static void rk4_step(Me *e, double t, const double *x, double h, double *xn)
{
    size_t i, n = e->nx;
    me_derivatives(e, t, x, e->k1);
    for (i = 0; i < n; i++) e->tmp[i] = x[i] + 0.5 * h * e->k1[i];
    me_derivatives(e, t + 0.5 * h, e->tmp, e->k2);
    for (i = 0; i < n; i++) e->tmp[i] = x[i] + 0.5 * h * e->k2[i];
    me_derivatives(e, t + 0.5 * h, e->tmp, e->k3);
    for (i = 0; i < n; i++) e->tmp[i] = x[i] + h * e->k3[i];
    me_derivatives(e, t + h, e->tmp, e->k4);
    for (i = 0; i < n; i++) xn[i] = x[i] + h / 6.0 * (e->k1[i] + 2.0 * e->k2[i] + 2.0 * e->k3[i] + e->k4[i]);
}

/* The indicators at (t, x) into z (the instance left at t, x) */
static void me_indicators(Me *e, double t, const double *x, double *z)
{
    const Fmi *f = e->f;
    fmi3Instance c = e->c;
    MCHECK(SetTime, e->m->SetTime(c, t));
    if (e->nx) MCHECK(SetContinuousStates, e->m->SetContinuousStates(c, x, e->nx));
    if (e->nz) MCHECK(GetEventIndicators, e->m->GetEventIndicators(c, z, e->nz));
}

/* A crossing from z0 to z1: a change of sign, or reaching 0 from either side */
static int me_crossed(size_t nz, const double *z0, const double *z1)
{
    size_t i;
    for (i = 0; i < nz; i++)
        if ((z0[i] > 0.0 && z1[i] <= 0.0) || (z0[i] < 0.0 && z1[i] >= 0.0)) return 1;
    return 0;
}

/* Event mode: fmi3UpdateDiscreteStates until no further iteration is wanted.  1 when the FMU
 * asks to terminate; *next_defined and *next_time (s) the next time event. */
static int me_event_iteration(Me *e, int *next_defined, double *next_time)
{
    const Fmi *f = e->f;
    fmi3Instance c = e->c;
    int it, term = 0;
    for (it = 0; it < MAX_EVENT_ITERATIONS; it++) {
        fmi3Boolean again = fmi3False, stop = fmi3False, nominals = fmi3False, values = fmi3False, defined = fmi3False;
        fmi3Float64 tn = 0.0;
        MCHECK(UpdateDiscreteStates, e->m->UpdateDiscreteStates(c, &again, &stop, &nominals, &values, &defined, &tn));
        *next_defined = defined != fmi3False;
        *next_time = tn;
        if (stop) term = 1;
        if (term || !again) return term;
    }
    die(1, "fmi3UpdateDiscreteStates asked for another iteration %d times", MAX_EVENT_ITERATIONS);
}

static double run_me_once(const Fmi *f, const FmiMe *m, const Args *a, int print)
{
    fmi3Instance c = m->InstantiateModelExchange("instance", a->guid, a->uri, fmi3False, fmi3False, NULL, logger);
    Me e;
    double *y = (double *)calloc((size_t)a->nout + 1, sizeof(double));
    double *x, *xn, *xl, *xr, *z, *zn, *zm;
    double t = a->start, t0, elapsed, next_time = 0.0;
    long long k = 0, since = 0;
    int next_defined = 0, done = 0;
    if (!c) die(1, "fmi3InstantiateModelExchange returned NULL");
    if (!y) die(2, "out of memory");
    memset(&e, 0, sizeof e);
    e.f = f; e.m = m; e.c = c;
    set_starts(f, c, a);
    check(f, c, F_EnterInitializationMode, f->EnterInitializationMode(c, fmi3False, 0.0, a->start, fmi3True, a->stop));
    check(f, c, F_ExitInitializationMode, f->ExitInitializationMode(c)); /* -> event mode */
    MCHECK(GetNumberOfContinuousStates, m->GetNumberOfContinuousStates(c, &e.nx));
    MCHECK(GetNumberOfEventIndicators, m->GetNumberOfEventIndicators(c, &e.nz));
    {
        size_t nx = e.nx + 1, nz = e.nz + 1; /* + 1: no zero-size allocations */
        double *blk = (double *)calloc(9 * nx + 3 * nz, sizeof(double));
        if (!blk) die(2, "out of memory");
        e.k1 = blk; e.k2 = e.k1 + nx; e.k3 = e.k2 + nx; e.k4 = e.k3 + nx; e.tmp = e.k4 + nx;
        x = e.tmp + nx; xn = x + nx; xl = xn + nx; xr = xl + nx;
        z = xr + nx; zn = z + nz; zm = zn + nz;
    }
    done = me_event_iteration(&e, &next_defined, &next_time);
    MCHECK(EnterContinuousTimeMode, m->EnterContinuousTimeMode(c));
    if (e.nx) MCHECK(GetContinuousStates, m->GetContinuousStates(c, x, e.nx));
    if (e.nz) MCHECK(GetEventIndicators, m->GetEventIndicators(c, z, e.nz));

    if (print) print_header(a);
    if (a->nout) check(f, c, F_GetFloat64, f->GetFloat64(c, a->out, (size_t)a->nout, y, (size_t)a->nout));
    if (print) print_row(a, t, y);
    t0 = now_s();
    while (!done && t < a->stop) {
        double t_end = t + a->step, t_new;
        fmi3Boolean enter = fmi3False, term = fmi3False;
        int state_event = 0, time_event = 0;
        if (t_end > a->stop) t_end = a->stop;
        if (next_defined && next_time <= t_end) { t_end = next_time; time_event = 1; }
        if (!(t_end > t)) die(1, "the next time event %.17g s is not after the time %.17g s", next_time, t);
        rk4_step(&e, t, x, t_end - t, xn);
        me_indicators(&e, t_end, xn, zn);
        t_new = t_end;
        if (me_crossed(e.nz, z, zn)) {
            /* bisect on [t, t_end]: the crossing lies in (tl, tr], the states at tr in xr */
            double tl = t, tr = t_end;
            memcpy(xr, xn, sizeof(double) * e.nx);
            while (tr - tl > EVENT_TOL_S) {
                double tm = 0.5 * (tl + tr);
                if (!(tm > tl && tm < tr)) break; /* no double between them */
                rk4_step(&e, t, x, tm - t, xl);
                me_indicators(&e, tm, xl, zm);
                if (me_crossed(e.nz, z, zm)) { tr = tm; memcpy(xr, xl, sizeof(double) * e.nx); }
                else tl = tm;
            }
            t_new = tr;
            memcpy(xn, xr, sizeof(double) * e.nx);
            me_indicators(&e, t_new, xn, zn); /* leave the instance at the event */
            state_event = 1;
            time_event = 0; /* the state event came first (or a time event at tr: see below) */
            if (next_defined && next_time <= t_new) time_event = 1;
        }
        MCHECK(CompletedIntegratorStep, m->CompletedIntegratorStep(c, fmi3True, &enter, &term));
        t = t_new;
        memcpy(x, xn, sizeof(double) * e.nx);
        memcpy(z, zn, sizeof(double) * e.nz);
        k++;
        since++;
        if (term) done = 1;
        else if (state_event || time_event || enter) {
            MCHECK(EnterEventMode, m->EnterEventMode(c));
            done = me_event_iteration(&e, &next_defined, &next_time);
            if (!done) {
                MCHECK(EnterContinuousTimeMode, m->EnterContinuousTimeMode(c));
                /* the event may have changed the states and the indicators */
                if (e.nx) MCHECK(GetContinuousStates, m->GetContinuousStates(c, x, e.nx));
                if (e.nz) MCHECK(GetEventIndicators, m->GetEventIndicators(c, z, e.nz));
            }
        }
        if (a->nout)
            check(f, c, F_GetFloat64, f->GetFloat64(c, a->out, (size_t)a->nout, y, (size_t)a->nout));
        if (!done && a->every > 0 && since >= a->every && t < a->stop && print) { print_row(a, t, y); since = 0; }
    }
    elapsed = now_s() - t0;
    if (print) print_row(a, t, y);
    check(f, c, F_Terminate, f->Terminate(c));
    f->FreeInstance(c);
    free(e.k1);
    free(y);
    fflush(stdout);
    return k > 0 ? elapsed / (double)k : 0.0;
}

static const char *usage =
    "usage: host3 DIR MODEL_IDENTIFIER TOKEN [--start T0] [--stop T] [--step H] [--real VR=X] [--int VR=N]\n"
    "             [--bool VR=0|1] [--string VR=TEXT] [--out VR,VR,...] [--every N] [--repeat K] [--quiet] [--me]";

static int run_main(int argc, char **argv)
{
    Args a;
    Lib lib;
    Fmi f;
    FmiMe m;
    int i, me = 0;
    double best = INFINITY;
    long long r;
    char *absdir, *res, *resabs, *path;
    args_init(&a, argc, argv, usage);
    for (i = 4; i < argc; i++) {
        const char *o = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(o, "--quiet")) { quiet = 1; continue; }
        if (!strcmp(o, "--me")) { me = 1; continue; }
        if (!v) die(2, "%s needs a value\n%s", o, usage);
        i++;
        if (!sim_option(&a, o, v)) die(2, "unknown option %s\n%s", o, usage);
    }
    if (!(a.stop >= a.start)) die(2, "--stop %.17g: must be >= --start %.17g", a.stop, a.start);
    absdir = absolute(a.dir);
    if (!absdir) die(2, "FMU folder %s: no such folder", a.dir);
    res = (char *)malloc(strlen(absdir) + 16);
    if (!res) die(2, "out of memory");
    sprintf(res, "%s/resources", absdir);
    resabs = absolute(res);
    /* FMI 3.0 (2.3.1): the resources folder as an absolute path with a trailing separator */
    path = (char *)malloc(strlen(resabs ? resabs : res) + 2);
    if (!path) die(2, "out of memory");
    sprintf(path, "%s/", resabs ? resabs : res);
    a.uri = path;
    a.dir = absdir;
    {
        char *lib_path = (char *)malloc(strlen(absdir) + strlen(a.id) + 64);
        if (!lib_path) die(2, "out of memory");
        sprintf(lib_path, "%s/binaries/" PLATFORM_DIR "/%s" LIB_EXT, absdir, a.id);
        load_functions(lib_path, &lib, (void **)&f, fn_names, F_COUNT);
        if (me)
            for (i = 0; i < M_COUNT; i++) {
                ((void **)&m)[i] = symbol(&lib, me_fn_names[i]);
                if (!((void **)&m)[i]) die(2, "%s does not export %s (needed by --me)", lib_path, me_fn_names[i]);
            }
        free(lib_path);
    }
    for (r = 0; r < a.repeat; r++) {
        double s = me ? run_me_once(&f, &m, &a, r == 0) : run_once(&f, &a, r == 0);
        if (s < best) best = s;
    }
    report_timing(&a, best);
    fflush(stdout);
    close_library(&lib);
    free(path); free(res); free(resabs); free(absdir);
    args_free(&a);
    return 0;
}

HOST_MAIN()
