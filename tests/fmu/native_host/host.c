/* A plain C99 FMI 2.0 co-simulation host for the tests and the benchmark (Linux: dlopen; Windows:
 * LoadLibraryExW).  No C++ runtime, no dependency but the C library and the OS.
 *
 *   host DIR ID GUID [--start T0] [--stop T] [--step H] [--real VR=X ...] [--int VR=N ...]
 *        [--bool VR=0|1 ...] [--string VR=TEXT ...] [--out VR,VR,...] [--every N] [--repeat K]
 *        [--quiet]
 *   host DIR ID GUID --fuzz SEED --fuzz-cases N --vr-range real:0-8,int:0,bool:0,string:0 [--quiet]
 *
 * DIR is an unzipped FMU; the library is DIR/binaries/<platform>/ID.<so|dll|dylib>.  Simulation
 * mode prints a CSV (time, then the --out Real VRs, %.17g) after initialization, every N steps and
 * at the end; the FMU's log messages go to stderr.  Exit 0; 1 when the FMU answered fmi2Error or
 * fmi2Fatal; 2 for bad arguments or a library that does not load.  --repeat K runs the whole
 * simulation K times (instantiate ... free) and prints `seconds_per_step=` of the fastest
 * repetition's step loop (doStep + fmi2GetReal of the --out VRs, every step) to stderr; the CSV is
 * printed by the first repetition only.
 *
 * Fuzz mode makes N random call sequences (a small deterministic PRNG seeded by SEED) with bad
 * values, calls in wrong states, NULL pointers the standard lets an FMU check, unknown value
 * references, FMU states (get/set/free/serialize/deserialize, corrupted and truncated bytes),
 * fmi2Reset and two instances at once.  It never calls a freed instance and never passes a pointer
 * the FMU could not check.  It prints the count of each returned status per function, exits 0, or
 * 3 when an FMU returned a value that is no fmi2Status.  A crash is what it looks for: run it under
 * valgrind or ASan and check the exit code. */
#define HOST_NAME "host"
#include "host_common.h"

#include "fmi2FunctionTypes.h"

#if defined(_WIN32)
#define PLATFORM_DIR "win64"
#elif defined(__APPLE__)
#define PLATFORM_DIR "darwin64"
#else
#define PLATFORM_DIR "linux64"
#endif

/* ------------------------------------------------------------------------------------------ */
/* The FMI functions                                                                           */

#define FMI_FUNCTIONS(X) \
    X(GetTypesPlatform) X(GetVersion) X(SetDebugLogging) X(Instantiate) X(FreeInstance) \
    X(SetupExperiment) X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset) \
    X(GetReal) X(GetInteger) X(GetBoolean) X(GetString) X(SetReal) X(SetInteger) X(SetBoolean) \
    X(SetString) X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize) \
    X(SerializeFMUstate) X(DeSerializeFMUstate) X(GetDirectionalDerivative) \
    X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep) X(CancelStep) X(GetStatus) \
    X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)

#define HOST_FN_TYPE(n) fmi2##n##TYPE
#define HOST_FN_PREFIX "fmi2"
HOST_FUNCTION_TABLE();

/* ------------------------------------------------------------------------------------------ */
/* Paths, the library                                                                           */

/* file:// URI of an absolute path (RFC 8089): every byte but unreserved ones, '/' and a drive
 * letter's ':' percent-encoded; Windows "C:/x" -> "file:///C:/x", "//server/share" -> "file://server/share". */
static char *file_uri(const char *abs)
{
    static const char hex[] = "0123456789ABCDEF";
    size_t n = strlen(abs), i, o = 0;
    char *u = (char *)malloc(3 * n + 16);
    const char *p = abs;
    if (!u) die(2, "out of memory");
    if (abs[0] == '/' && abs[1] == '/') {
        memcpy(u, "file:", 5); o = 5;  /* UNC: the server becomes the authority */
    } else if (abs[0] == '/') {
        memcpy(u, "file://", 7); o = 7;
    } else {
        memcpy(u, "file:///", 8); o = 8;
    }
    for (i = 0; p[i]; i++) {
        unsigned char c = (unsigned char)p[i];
        int keep = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-'
                   || c == '.' || c == '_' || c == '~' || c == '/' || (c == ':' && i == 1 && abs[0] != '/');
        if (keep) {
            u[o++] = (char)c;
        } else {
            u[o++] = '%'; u[o++] = hex[c >> 4]; u[o++] = hex[c & 15];
        }
    }
    u[o] = 0;
    return u;
}


static void load(const char *dir, const char *id, Lib *lib, Fmi *f)
{
    char *path = (char *)malloc(strlen(dir) + strlen(id) + 64);
    if (!path) die(2, "out of memory");
    sprintf(path, "%s/binaries/" PLATFORM_DIR "/%s" LIB_EXT, dir, id);
    load_functions(path, lib, (void **)f, fn_names, F_COUNT);
    free(path);
}


/* ------------------------------------------------------------------------------------------ */
/* Callbacks                                                                                    */

static const char *status_name(int s)
{
    static const char *n[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
    return s >= 0 && s <= 5 ? n[s] : "invalid";
}

static unsigned long log_count = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    va_list ap;
    (void)env;
    log_count++;
    if (quiet) return;
    fprintf(stderr, "[%s] %s %s: ", status_name((int)status), name ? name : "(null)", category ? category : "(null)");
    if (message) {
        va_start(ap, message);
        vfprintf(stderr, message, ap);
        va_end(ap);
    }
    fputc('\n', stderr);
}

static void *alloc_mem(size_t n, size_t size) { return calloc(n ? n : 1, size ? size : 1); }
static void free_mem(void *p) { free(p); }

static fmi2CallbackFunctions callbacks = {logger, alloc_mem, free_mem, NULL, NULL};

/* ------------------------------------------------------------------------------------------ */

/* ------------------------------------------------------------------------------------------ */
/* Simulation mode                                                                              */


/* A failed call: log it, free what may be freed, exit 1 (fmi2Fatal: touch nothing more). */
static void check(const Fmi *f, fmi2Component c, int fn, fmi2Status st)
{
    if (st == fmi2OK || st == fmi2Warning) return;
    fprintf(stderr, "host: %s returned fmi2%s\n", fn_names[fn], status_name((int)st));
    if (st != fmi2Fatal && c) f->FreeInstance(c);
    exit(1);
}

static double run_once(const Fmi *f, const Args *a, int print)
{
    fmi2Component c = f->Instantiate("instance", fmi2CoSimulation, a->guid, a->uri, &callbacks, fmi2False, fmi2False);
    double *y = (double *)calloc((size_t)a->nout + 1, sizeof(double));
    double t0, elapsed, t = a->start;
    long long k, n, since = 0;
    int i, done = 0;
    if (!c) die(1, "fmi2Instantiate returned NULL");
    if (!y) die(2, "out of memory");
    for (i = 0; i < a->nreal; i++) check(f, c, F_SetReal, f->SetReal(c, &a->reals[i].vr, 1, &a->reals[i].x));
    for (i = 0; i < a->nint; i++) {
        fmi2Integer v = (fmi2Integer)a->ints[i].i;
        check(f, c, F_SetInteger, f->SetInteger(c, &a->ints[i].vr, 1, &v));
    }
    for (i = 0; i < a->nbool; i++) {
        fmi2Boolean v = (fmi2Boolean)a->bools[i].i;
        check(f, c, F_SetBoolean, f->SetBoolean(c, &a->bools[i].vr, 1, &v));
    }
    for (i = 0; i < a->nstring; i++) check(f, c, F_SetString, f->SetString(c, &a->strings[i].vr, 1, &a->strings[i].s));
    check(f, c, F_SetupExperiment, f->SetupExperiment(c, fmi2False, 0.0, a->start, fmi2True, a->stop));
    check(f, c, F_EnterInitializationMode, f->EnterInitializationMode(c));
    check(f, c, F_ExitInitializationMode, f->ExitInitializationMode(c));

    if (print) print_header(a);
#define ROW() do { if (print) print_row(a, t, y); } while (0)
    if (a->nout) check(f, c, F_GetReal, f->GetReal(c, a->out, (size_t)a->nout, y));
    ROW();
    n = step_count(a);
    t0 = now_s();
    for (k = 0; k < n && !done; k++) {
        double tk = a->start + (double)k * a->step, tn = step_end(a, k, n);
        fmi2Status st = f->DoStep(c, tk, tn - tk, fmi2True);
        if (st == fmi2Discard) {
            /* The FMU stopped early: where it got to, and whether it wants the simulation to end. */
            fmi2Boolean term = fmi2False;
            fmi2Real last = tk;
            if (f->GetRealStatus(c, fmi2LastSuccessfulTime, &last) == fmi2OK) t = last;
            f->GetBooleanStatus(c, fmi2Terminated, &term);
            fprintf(stderr, "host: fmi2DoStep returned fmi2Discard at t=%.17g (terminated=%d)\n", tk, (int)term);
            done = 1;
        } else {
            check(f, c, F_DoStep, st);
            t = tn;
        }
        if (a->nout) check(f, c, F_GetReal, f->GetReal(c, a->out, (size_t)a->nout, y));
        since++;
        if (!done && a->every > 0 && since >= a->every && k + 1 < n) { ROW(); since = 0; }
    }
    elapsed = now_s() - t0;
    ROW();
#undef ROW
    check(f, c, F_Terminate, f->Terminate(c));
    f->FreeInstance(c);
    free(y);
    fflush(stdout);
    return k > 0 ? elapsed / (double)k : 0.0;
}

/* ------------------------------------------------------------------------------------------ */
/* Fuzz mode                                                                                    */

static uint64_t rng_state;

static uint64_t rnd(void) /* splitmix64: small, deterministic on every platform */
{
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static unsigned below(unsigned n) { return n ? (unsigned)(rnd() % n) : 0; }
static int chance(unsigned percent) { return below(100) < percent; }

typedef struct { unsigned lo, hi; } Range;
#define MAX_RANGES 16
typedef struct { Range r[MAX_RANGES]; int n; } Ranges;
static Ranges vr_ranges[4]; /* real, int, bool, string */

static fmi2ValueReference pick_vr(int type)
{
    Ranges *rs = &vr_ranges[type];
    if (rs->n == 0 || chance(15)) {
        /* An unknown value reference: far outside, just past the end, or the largest. */
        unsigned top = 0;
        int i;
        for (i = 0; i < rs->n; i++) if (rs->r[i].hi > top) top = rs->r[i].hi;
        switch (below(3)) {
        case 0: return top + 1;
        case 1: return 0xFFFFFFFFu;
        default: return (fmi2ValueReference)(rnd() & 0xFFFFFFu);
        }
    } else {
        Range *r = &rs->r[below((unsigned)rs->n)];
        return r->lo + below(r->hi - r->lo + 1);
    }
}

static double pick_real(void)
{
    static const double special[] = {0.0, -0.0, 1.0, -1.0, 0.5, 1e-300, -1e-300, 1e300, -1e300,
                                     DBL_MAX, -DBL_MAX, DBL_MIN, 4.9e-324, 100.0, -100.0, 1e6};
    switch (below(6)) {
    case 0: return NAN;
    case 1: return chance(50) ? INFINITY : -INFINITY;
    case 2: case 3: return special[below(sizeof special / sizeof special[0])];
    default: {
        /* Separate statements: the order of two PRNG draws in one expression is unspecified. */
        double u = (double)(rnd() >> 11) / 9007199254740992.0 - 0.5;
        return u * pow(10.0, (double)below(12) - 3.0);
    }
    }
}

static int pick_int(void)
{
    static const int special[] = {0, 1, -1, 2, INT_MAX, INT_MIN, 1000000, -1000000};
    return chance(60) ? special[below(8)] : (int)(uint32_t)rnd();
}

static int pick_bool(void)
{
    static const int special[] = {fmi2True, fmi2False, fmi2True, fmi2False, 2, -1, INT_MAX};
    return special[below(7)];
}

static char long_text[1200];

static const char *pick_text(void)
{
    static const char *texts[] = {"", "a", "enterprise", "%s%s%n%x", "\xc3\xa9t\xc3\xa9 \xe2\x82\xac", "../../etc/passwd",
                                  "1e309", "nan", " ", "\t\n"};
    if (chance(10)) return long_text;
    return texts[below(sizeof texts / sizeof texts[0])];
}

#define NSLOT 3
typedef struct {
    fmi2Component c;
    fmi2FMUstate slot[NSLOT];
    double t;        /* the host's idea of the FMU's time (s) */
    int fatal;       /* after fmi2Fatal nothing more is called */
} Inst;

static unsigned long counts[F_COUNT][7]; /* per function: OK..Pending, invalid */
static unsigned long n_instantiate_null = 0, n_invalid = 0;

static fmi2Status note(int fn, fmi2Status st)
{
    int s = (int)st;
    if (s < 0 || s > 5) { counts[fn][6]++; n_invalid++; fprintf(stderr, "host: %s returned %d, no fmi2Status\n", fn_names[fn], s); }
    else counts[fn][s]++;
    return st;
}

static void fuzz_instantiate(const Fmi *f, const Args *a, Inst *in)
{
    const char *guid = a->guid;
    fmi2Type type = fmi2CoSimulation;
    const char *name = "fuzz";
    int k = (int)below(10);
    if (k == 0) guid = "{00000000-0000-0000-0000-000000000000}";
    else if (k == 1) type = fmi2ModelExchange;
    else if (k == 2) name = "";
    memset(in, 0, sizeof *in);
    in->c = f->Instantiate(name, type, guid, a->uri, &callbacks, fmi2False, chance(30) ? fmi2True : fmi2False);
    if (!in->c) n_instantiate_null++;
    counts[F_Instantiate][in->c ? 0 : 3]++;
}

static void fuzz_release(const Fmi *f, Inst *in)
{
    int i;
    if (!in->c) return;
    if (!in->fatal) {
        /* The host frees the states it holds before the instance (FMI 2.0: states are the host's). */
        for (i = 0; i < NSLOT; i++)
            if (in->slot[i]) { note(F_FreeFMUstate, f->FreeFMUstate(in->c, &in->slot[i])); in->slot[i] = NULL; }
        f->FreeInstance(in->c);
        counts[F_FreeInstance][0]++;
    }
    memset(in, 0, sizeof *in);
}

static void fuzz_call(const Fmi *f, const Args *a, Inst *in)
{
    fmi2Component c = in->c;
    fmi2ValueReference vr[4];
    double rv[4];
    int iv[4];
    fmi2String sv[4];
    size_t n = below(5), i;
    /* nvr = 0 comes with NULL arrays half the time: the standard allows them then. */
    int null_arrays = n == 0 && chance(50);
    fmi2Status st = fmi2OK;
    int op = (int)below(27);
    for (i = 0; i < 4; i++) vr[i] = 0;
    switch (op) {
    case 0: {
        int tol_defined = chance(50), stop_defined;
        double tol = pick_real(), t0 = chance(70) ? 0.0 : pick_real(), t1;
        stop_defined = chance(50);
        t1 = chance(50) ? 10.0 : pick_real();
        st = note(F_SetupExperiment, f->SetupExperiment(c, tol_defined, tol, t0, stop_defined, t1));
        break;
    }
    case 1: st = note(F_EnterInitializationMode, f->EnterInitializationMode(c)); break;
    case 2: st = note(F_ExitInitializationMode, f->ExitInitializationMode(c)); break;
    case 3: st = note(F_Terminate, f->Terminate(c)); break;
    case 4: st = note(F_Reset, f->Reset(c)); if (st <= fmi2Warning) in->t = 0; break;
    case 5: case 6: {
        int type = (int)below(4);
        for (i = 0; i < n; i++) vr[i] = pick_vr(type);
        switch (type) {
        case 0: for (i = 0; i < n; i++) rv[i] = pick_real();
            st = note(F_SetReal, f->SetReal(c, null_arrays ? NULL : vr, n, null_arrays ? NULL : rv)); break;
        case 1: for (i = 0; i < n; i++) iv[i] = pick_int();
            st = note(F_SetInteger, f->SetInteger(c, null_arrays ? NULL : vr, n, null_arrays ? NULL : iv)); break;
        case 2: for (i = 0; i < n; i++) iv[i] = pick_bool();
            st = note(F_SetBoolean, f->SetBoolean(c, null_arrays ? NULL : vr, n, null_arrays ? NULL : iv)); break;
        default:
            /* A NULL string inside the array: a value the FMU can check. */
            for (i = 0; i < n; i++) sv[i] = chance(15) ? NULL : pick_text();
            st = note(F_SetString, f->SetString(c, null_arrays ? NULL : vr, n, null_arrays ? NULL : sv)); break;
        }
        break;
    }
    case 7: case 8: case 9: {
        int type = (int)below(4);
        for (i = 0; i < n; i++) vr[i] = pick_vr(type);
        switch (type) {
        case 0: st = note(F_GetReal, f->GetReal(c, null_arrays ? NULL : vr, n, null_arrays ? NULL : rv)); break;
        case 1: st = note(F_GetInteger, f->GetInteger(c, null_arrays ? NULL : vr, n, null_arrays ? NULL : iv)); break;
        case 2: st = note(F_GetBoolean, f->GetBoolean(c, null_arrays ? NULL : vr, n, null_arrays ? NULL : iv)); break;
        default:
            st = note(F_GetString, f->GetString(c, null_arrays ? NULL : vr, n, null_arrays ? NULL : sv));
            /* Read what came back: under valgrind a dangling pointer shows here. */
            if (st <= fmi2Warning) for (i = 0; i < n; i++) if (sv[i]) (void)strlen(sv[i]);
            break;
        }
        break;
    }
    case 10: case 11: case 12: case 13: {
        /* doStep: mostly well-formed, sometimes bad step sizes or communication points. */
        double h = chance(60) ? a->step : pick_real();
        double t = chance(75) ? in->t : (chance(50) ? in->t + 1.0 : pick_real());
        st = note(F_DoStep, f->DoStep(c, t, h, chance(50)));
        if (st <= fmi2Warning) in->t = t + h;
        break;
    }
    case 14: case 15: {
        int s = (int)below(NSLOT);
        st = note(F_GetFMUstate, f->GetFMUstate(c, &in->slot[s]));
        break;
    }
    case 16: {
        int s = (int)below(NSLOT);
        /* Only states this instance made (or NULL, which the FMU can check). */
        st = note(F_SetFMUstate, f->SetFMUstate(c, in->slot[s]));
        break;
    }
    case 17: {
        int s = (int)below(NSLOT);
        st = note(F_FreeFMUstate, f->FreeFMUstate(c, &in->slot[s]));
        in->slot[s] = NULL; /* even on an error: a leak is better than a double free */
        break;
    }
    case 18: case 19: {
        /* Serialize a state, maybe damage the bytes, read them back into an empty slot. */
        int s = (int)below(NSLOT), e = (int)below(NSLOT);
        size_t size = 0;
        char *buf;
        if (!in->slot[s]) {
            st = note(F_SerializedFMUstateSize, f->SerializedFMUstateSize(c, NULL, &size));
            break;
        }
        st = note(F_SerializedFMUstateSize, f->SerializedFMUstateSize(c, in->slot[s], &size));
        if (st > fmi2Warning || size > (1u << 26)) break;
        buf = (char *)malloc(size + 1);
        if (!buf) break;
        st = note(F_SerializeFMUstate, f->SerializeFMUstate(c, in->slot[s], buf, size));
        if (st <= fmi2Warning) {
            size_t use = size;
            int damage = (int)below(4);
            if (damage == 1 && size) { size_t at = below((unsigned)size); buf[at] ^= (char)(1 + below(255)); }
            else if (damage == 2 && size) { size_t j; for (j = 0; j < size; j++) buf[j] = (char)rnd(); }
            else if (damage == 3 && size) use = below((unsigned)size); /* truncated */
            if (in->slot[e]) { note(F_FreeFMUstate, f->FreeFMUstate(c, &in->slot[e])); in->slot[e] = NULL; }
            st = note(F_DeSerializeFMUstate, f->DeSerializeFMUstate(c, buf, use, &in->slot[e]));
            if (st > fmi2Warning) in->slot[e] = NULL;
        }
        free(buf);
        break;
    }
    case 20: {
        /* Bytes that never were a state; a NULL buffer with size 0. */
        int e = (int)below(NSLOT);
        size_t len = below(600), j;
        char *buf = (char *)malloc(len + 1);
        if (!buf) break;
        for (j = 0; j < len; j++) buf[j] = (char)rnd();
        if (in->slot[e]) { note(F_FreeFMUstate, f->FreeFMUstate(c, &in->slot[e])); in->slot[e] = NULL; }
        st = note(F_DeSerializeFMUstate, f->DeSerializeFMUstate(c, len ? buf : NULL, len, &in->slot[e]));
        if (st > fmi2Warning) in->slot[e] = NULL;
        free(buf);
        break;
    }
    case 21: {
        static const char *cats[] = {"logAll", "logStatusError", "no-such-category"};
        size_t nc = below(4);
        st = note(F_SetDebugLogging, f->SetDebugLogging(c, chance(50), nc > 3 ? 3 : nc, nc ? cats : NULL));
        break;
    }
    case 22: {
        fmi2Status sv_ = fmi2OK;
        fmi2Real r = 0;
        fmi2Integer ii = 0;
        fmi2Boolean b = 0;
        fmi2String s = NULL;
        fmi2StatusKind kind = (fmi2StatusKind)below(4);
        switch (below(5)) {
        case 0: st = note(F_GetStatus, f->GetStatus(c, kind, &sv_)); break;
        case 1: st = note(F_GetRealStatus, f->GetRealStatus(c, kind, &r)); break;
        case 2: st = note(F_GetIntegerStatus, f->GetIntegerStatus(c, kind, &ii)); break;
        case 3: st = note(F_GetBooleanStatus, f->GetBooleanStatus(c, kind, &b)); break;
        default: st = note(F_GetStringStatus, f->GetStringStatus(c, kind, &s));
            if (st <= fmi2Warning && s) (void)strlen(s);
            break;
        }
        break;
    }
    case 23: {
        for (i = 0; i < n; i++) { vr[i] = pick_vr(0); rv[i] = pick_real(); iv[i] = 1; }
        if (chance(50)) st = note(F_SetRealInputDerivatives, f->SetRealInputDerivatives(c, null_arrays ? NULL : vr, n,
                                                                                          null_arrays ? NULL : iv, null_arrays ? NULL : rv));
        else st = note(F_GetRealOutputDerivatives, f->GetRealOutputDerivatives(c, null_arrays ? NULL : vr, n,
                                                                                 null_arrays ? NULL : iv, null_arrays ? NULL : rv));
        break;
    }
    case 24: {
        double dz[4];
        for (i = 0; i < n; i++) { vr[i] = pick_vr(0); rv[i] = pick_real(); }
        st = note(F_GetDirectionalDerivative, f->GetDirectionalDerivative(c, null_arrays ? NULL : vr, n, null_arrays ? NULL : vr, n,
                                                                           null_arrays ? NULL : rv, null_arrays ? NULL : dz));
        break;
    }
    case 25: st = note(F_CancelStep, f->CancelStep(c)); break;
    default: {
        /* A well-formed start, so later calls reach step mode often: half the time from a reset,
         * which an FMU accepts in any state but fatal (strict FMUs stay in error after a refusal). */
        if (chance(50)) note(F_Reset, f->Reset(c));
        st = note(F_SetupExperiment, f->SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        if (st <= fmi2Warning) st = note(F_EnterInitializationMode, f->EnterInitializationMode(c));
        if (st <= fmi2Warning) st = note(F_ExitInitializationMode, f->ExitInitializationMode(c));
        if (st <= fmi2Warning) in->t = 0;
        break;
    }
    }
    if (st == fmi2Fatal) in->fatal = 1;
}

static int fuzz(const Fmi *f, const Args *a, uint64_t seed, long long cases)
{
    Inst inst[2];
    long long k;
    int i, j;
    memset(long_text, 'x', sizeof long_text - 1);
    long_text[sizeof long_text - 1] = 0;
    rng_state = seed;
    memset(inst, 0, sizeof inst);
    for (k = 0; k < cases; k++) {
        int ncalls = 5 + (int)below(60), two = chance(30);
        for (j = 0; j < ncalls; j++) {
            Inst *in = &inst[two ? below(2) : 0];
            if (!in->c) { fuzz_instantiate(f, a, in); continue; }
            if (in->fatal) break; /* fmi2Fatal: no further call to any instance */
            if (chance(3)) { fuzz_release(f, in); continue; }
            fuzz_call(f, a, in);
        }
        for (i = 0; i < 2; i++) fuzz_release(f, &inst[i]);
    }
    printf("function,OK,Warning,Discard,Error,Fatal,Pending,invalid\n");
    {
        unsigned long tot[7] = {0};
        for (i = 0; i < F_COUNT; i++) {
            unsigned long sum = 0;
            for (j = 0; j < 7; j++) { sum += counts[i][j]; tot[j] += counts[i][j]; }
            if (!sum) continue;
            printf("%s", fn_names[i]);
            for (j = 0; j < 7; j++) printf(",%lu", counts[i][j]);
            printf("\n");
        }
        printf("total");
        for (j = 0; j < 7; j++) printf(",%lu", tot[j]);
        printf("\n");
        fprintf(stderr, "fuzz: cases=%lld ok=%lu warning=%lu discard=%lu error=%lu fatal=%lu pending=%lu invalid=%lu "
                "instantiate_null=%lu log_messages=%lu\n", cases, tot[0], tot[1], tot[2], tot[3], tot[4], tot[5], tot[6],
                n_instantiate_null, log_count);
    }
    return n_invalid ? 3 : 0;
}

/* ------------------------------------------------------------------------------------------ */
/* Arguments                                                                                    */

static const char *usage =
    "usage: host DIR MODEL_IDENTIFIER GUID [--start T0] [--stop T] [--step H] [--real VR=X] [--int VR=N]\n"
    "            [--bool VR=0|1] [--string VR=TEXT] [--out VR,VR,...] [--every N] [--repeat K] [--quiet]\n"
    "       host DIR MODEL_IDENTIFIER GUID --fuzz SEED --fuzz-cases N --vr-range real:0-8,int:0,... [--quiet]";


static void parse_ranges(const char *spec)
{
    char *buf = (char *)malloc(strlen(spec) + 1), *tok, *next;
    if (!buf) die(2, "out of memory");
    strcpy(buf, spec);
    for (tok = buf; tok; tok = next) {
        char *colon, *dash;
        int type = 0;
        long long lo = 0, hi = 0;
        Ranges *rs;
        next = strchr(tok, ',');
        if (next) *next++ = 0;
        if (!*tok) continue;
        colon = strchr(tok, ':');
        if (!colon) die(2, "--vr-range %s: each entry is TYPE:LO-HI or TYPE:VR (TYPE real, int, bool, string)", spec);
        *colon = 0;
        if (!strcmp(tok, "real")) type = 0;
        else if (!strcmp(tok, "int")) type = 1;
        else if (!strcmp(tok, "bool")) type = 2;
        else if (!strcmp(tok, "string")) type = 3;
        else die(2, "--vr-range: type %s is not real, int, bool or string", tok);
        dash = strchr(colon + 1, '-');
        if (dash) *dash = 0;
        if (!parse_long(colon + 1, 0, 0xFFFFFFFELL, &lo) || !parse_long(dash ? dash + 1 : colon + 1, lo, 0xFFFFFFFELL, &hi))
            die(2, "--vr-range %s: LO-HI must be unsigned integers with LO <= HI", spec);
        rs = &vr_ranges[type];
        if (rs->n >= MAX_RANGES) die(2, "--vr-range: at most %d ranges per type", MAX_RANGES);
        rs->r[rs->n].lo = (unsigned)lo;
        rs->r[rs->n].hi = (unsigned)hi;
        rs->n++;
    }
    free(buf);
}



static int run_main(int argc, char **argv)
{
    Args a;
    Lib lib;
    Fmi f;
    int i, fuzzing = 0, have_ranges = 0, rc = 0;
    long long cases = 0;
    uint64_t seed = 0;
    char *absdir, *res, *resabs;
    args_init(&a, argc, argv, usage);
    for (i = 4; i < argc; i++) {
        const char *o = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        long long n;
        if (!strcmp(o, "--quiet")) { quiet = 1; continue; }
        if (!v) die(2, "%s needs a value\n%s", o, usage);
        i++;
        if (sim_option(&a, o, v)) continue;
        if (!strcmp(o, "--fuzz")) {
            char *end;
            unsigned long long s = strtoull(v, &end, 10);
            if (end == v || *end) die(2, "--fuzz %s: the seed is an unsigned integer", v);
            seed = (uint64_t)s; fuzzing = 1;
        }
        else if (!strcmp(o, "--fuzz-cases")) { if (!parse_long(v, 1, LLONG_MAX, &n)) die(2, "--fuzz-cases %s: an integer >= 1", v); cases = n; }
        else if (!strcmp(o, "--vr-range")) { parse_ranges(v); have_ranges = 1; }
        else die(2, "unknown option %s\n%s", o, usage);
    }
    if (!(a.stop >= a.start)) die(2, "--stop %.17g: must be >= --start %.17g", a.stop, a.start);
    if (fuzzing && (!cases || !have_ranges)) die(2, "--fuzz needs --fuzz-cases N and --vr-range");
    absdir = absolute(a.dir);
    if (!absdir) die(2, "FMU folder %s: no such folder", a.dir);
    res = (char *)malloc(strlen(absdir) + 16);
    if (!res) die(2, "out of memory");
    sprintf(res, "%s/resources", absdir);
    resabs = absolute(res);
    a.uri = file_uri(resabs ? resabs : res);
    a.dir = absdir;
    load(a.dir, a.id, &lib, &f);
    if (fuzzing) {
        rc = fuzz(&f, &a, seed, cases);
    } else {
        double best = INFINITY;
        long long r;
        for (r = 0; r < a.repeat; r++) {
            double s = run_once(&f, &a, r == 0);
            if (s < best) best = s;
        }
        report_timing(&a, best);
    }
    fflush(stdout);
    /* Everything freed, the library too, so valgrind's leak report is about the FMU alone. */
    close_library(&lib);
    free((char *)a.uri); free(res); free(resabs); free(absdir);
    args_free(&a);
    return rc;
}

HOST_MAIN()
