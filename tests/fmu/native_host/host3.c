/* A plain C99 FMI 3.0 co-simulation host for the tests and the benchmark (Linux: dlopen; Windows:
 * LoadLibraryExW), the FMI 3.0 twin of host.c's simulation mode (host_common.h holds what they share).
 *
 *   host3 DIR ID TOKEN [--start T0] [--stop T] [--step H] [--real VR=X ...] [--int VR=N ...]
 *         [--bool VR=0|1 ...] [--string VR=TEXT ...] [--out VR,VR,...] [--every N] [--repeat K]
 *         [--quiet]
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
 * (fmi3DoStep + fmi3GetFloat64 of the --out VRs, every step) to stderr. */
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
static void check(const Fmi *f, fmi3Instance c, int fn, fmi3Status st)
{
    if (st == fmi3OK || st == fmi3Warning) return;
    fprintf(stderr, "host3: %s returned fmi3%s\n", fn_names[fn], status_name((int)st));
    if (st != fmi3Fatal && c) f->FreeInstance(c);
    exit(1);
}

static double run_once(const Fmi *f, const Args *a, int print)
{
    fmi3Instance c = f->InstantiateCoSimulation("instance", a->guid, a->uri, fmi3False, fmi3False, fmi3False,
                                                fmi3False, NULL, 0, NULL, logger, NULL);
    double *y = (double *)calloc((size_t)a->nout + 1, sizeof(double));
    double t0, elapsed, t = a->start;
    long long k, n, since = 0;
    int i, done = 0;
    if (!c) die(1, "fmi3InstantiateCoSimulation returned NULL");
    if (!y) die(2, "out of memory");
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

static const char *usage =
    "usage: host3 DIR MODEL_IDENTIFIER TOKEN [--start T0] [--stop T] [--step H] [--real VR=X] [--int VR=N]\n"
    "             [--bool VR=0|1] [--string VR=TEXT] [--out VR,VR,...] [--every N] [--repeat K] [--quiet]";

static int run_main(int argc, char **argv)
{
    Args a;
    Lib lib;
    Fmi f;
    int i;
    double best = INFINITY;
    long long r;
    char *absdir, *res, *resabs, *path;
    args_init(&a, argc, argv, usage);
    for (i = 4; i < argc; i++) {
        const char *o = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(o, "--quiet")) { quiet = 1; continue; }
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
        free(lib_path);
    }
    for (r = 0; r < a.repeat; r++) {
        double s = run_once(&f, &a, r == 0);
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
