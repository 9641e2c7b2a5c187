/* What the C test hosts (host.c: FMI 2.0, host3.c: FMI 3.0) share: messages and exit codes, paths
 * and the library (Linux dlopen, Windows LoadLibraryExW), the clock, numbers parsed and printed the
 * same on every C runtime, and the simulation mode's command line.  Plain C99; static functions of
 * a header included by one host each (no library of its own to build).
 *
 * A host defines HOST_NAME ("host", "host3") before including this and a run_main(argc, argv)
 * after; HOST_MAIN() then gives main (UTF-8 arguments on Windows). */
#ifndef RK_HOST_COMMON_H
#define RK_HOST_COMMON_H

#ifndef _WIN32
#define _XOPEN_SOURCE 700 /* realpath, clock_gettime */
#endif

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#include <shellapi.h>
#else
#include <dlfcn.h>
#include <time.h>
#endif

#if defined(_WIN32)
#define LIB_EXT ".dll"
#elif defined(__APPLE__)
#define LIB_EXT ".dylib"
#else
#define LIB_EXT ".so"
#endif

static int quiet = 0;

#if defined(__GNUC__)
__attribute__((noreturn, format(printf, 2, 3)))
#endif
static void die(int code, const char *fmt, ...);
static void die(int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs(HOST_NAME ": ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(code);
}

#ifdef _WIN32
static wchar_t *widen(const char *s)
{
    int n = MultiByteToWideChar(CP_UTF8, 0, s, -1, NULL, 0);
    wchar_t *w = (wchar_t *)malloc(sizeof(wchar_t) * (size_t)(n > 0 ? n : 1));
    if (!w) die(2, "out of memory");
    if (n <= 0 || !MultiByteToWideChar(CP_UTF8, 0, s, -1, w, n)) w[0] = 0;
    return w;
}

static char *narrow(const wchar_t *w)
{
    int n = WideCharToMultiByte(CP_UTF8, 0, w, -1, NULL, 0, NULL, NULL);
    char *s = (char *)malloc((size_t)(n > 0 ? n : 1));
    if (!s) die(2, "out of memory");
    if (n <= 0 || !WideCharToMultiByte(CP_UTF8, 0, w, -1, s, n, NULL, NULL)) s[0] = 0;
    return s;
}
#endif

/* The absolute form of a path, UTF-8 (forward slashes on Windows); malloc'ed; NULL if missing. */
static char *absolute(const char *path)
{
#ifdef _WIN32
    wchar_t *w = widen(path);
    DWORD n = GetFullPathNameW(w, 0, NULL, NULL);
    wchar_t *full;
    char *s, *p;
    if (!n) { free(w); return NULL; }
    full = (wchar_t *)malloc(sizeof(wchar_t) * n);
    if (!full || !GetFullPathNameW(w, n, full, NULL)) die(2, "cannot resolve path %s", path);
    free(w);
    if (GetFileAttributesW(full) == INVALID_FILE_ATTRIBUTES) { free(full); return NULL; }
    s = narrow(full);
    free(full);
    for (p = s; *p; p++) if (*p == '\\') *p = '/';
    return s;
#else
    char *r = realpath(path, NULL);
    return r;
#endif
}

typedef struct {
#ifdef _WIN32
    HMODULE h;
#else
    void *h;
#endif
} Lib;

static void *symbol(Lib *lib, const char *name)
{
#ifdef _WIN32
    return (void *)GetProcAddress(lib->h, name);
#else
    return dlsym(lib->h, name);
#endif
}

static double now_s(void)
{
#ifdef _WIN32
    LARGE_INTEGER c, fq;
    QueryPerformanceCounter(&c);
    QueryPerformanceFrequency(&fq);
    return (double)c.QuadPart / (double)fq.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
#endif
}

/* Numbers: parsed and printed by hand where C runtimes differ (msvcrt has no "nan"/"inf").      */

static int parse_double(const char *s, double *x)
{
    char *end;
    const char *p = s;
    int neg = 0;
    if (*p == '-' || *p == '+') { neg = *p == '-'; p++; }
    if (!strcmp(p, "nan") || !strcmp(p, "NaN")) { *x = neg ? -NAN : NAN; return 1; }
    if (!strcmp(p, "inf") || !strcmp(p, "Inf") || !strcmp(p, "infinity")) { *x = neg ? -INFINITY : INFINITY; return 1; }
    *x = strtod(s, &end);
    return end != s && *end == 0;
}

/* long is 32 bits on Windows: value references (up to 2^32-1) need long long. */
static int parse_long(const char *s, long long lo, long long hi, long long *v)
{
    char *end;
    long long x = strtoll(s, &end, 10);
    if (end == s || *end) return 0;
    if (x < lo || x > hi) return 0;
    *v = x;
    return 1;
}

static void print_double(double x)
{
    if (isnan(x)) fputs("nan", stdout);
    else if (isinf(x)) fputs(x > 0 ? "inf" : "-inf", stdout);
    else printf("%.17g", x);
}

/* The library at path: its handle, or exit 2 saying why. */
static void open_library(const char *path, Lib *lib)
{
#ifdef _WIN32
    wchar_t *w = widen(path), *q;
    for (q = w; *q; q++) if (*q == L'/') *q = L'\\';
    /* Altered search path: DLLs the FMU needs are looked for beside it first. */
    lib->h = LoadLibraryExW(w, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
    free(w);
    if (!lib->h) die(2, "cannot load %s (Windows error %lu)", path, (unsigned long)GetLastError());
#else
    lib->h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib->h) die(2, "cannot load %s: %s", path, dlerror());
#endif
}

/* The library at path and its functions names[0 .. n-1] into slots (exit 2 when one is missing).
 * Function pointers are stored through void* slots: POSIX dlsym's own convention. */
static void load_functions(const char *path, Lib *lib, void **slots, const char *const names[], int n)
{
    int i;
    open_library(path, lib);
    for (i = 0; i < n; i++) {
        slots[i] = symbol(lib, names[i]);
        if (!slots[i]) die(2, "%s does not export %s", path, names[i]);
    }
}

static void close_library(Lib *lib)
{
#ifdef _WIN32
    FreeLibrary(lib->h);
#else
    dlclose(lib->h);
#endif
}

/* The host's table of FMI functions from its FMI_FUNCTIONS(X) list, HOST_FN_TYPE(n) (the
 * function's type) and HOST_FN_PREFIX ("fmi2", "fmi3"): a struct Fmi of pointers, indices F_<n>
 * and F_COUNT, and fn_names. */
#define HOST_FIELD_(n) HOST_FN_TYPE(n) *n;
#define HOST_INDEX_(n) F_##n,
#define HOST_NAME_(n) HOST_FN_PREFIX #n,
#define HOST_FUNCTION_TABLE()                                    \
    typedef struct { FMI_FUNCTIONS(HOST_FIELD_) } Fmi;           \
    enum { FMI_FUNCTIONS(HOST_INDEX_) F_COUNT };                 \
    static const char *const fn_names[] = {FMI_FUNCTIONS(HOST_NAME_)}

/* ------------------------------------------------------------------------------------------ */
/* The simulation mode's command line                                                          */

typedef struct { unsigned vr; double x; long long i; const char *s; } Setting;

typedef struct {
    const char *dir, *id, *guid, *uri;
    double start, stop, step;
    Setting *reals, *ints, *bools, *strings;
    int nreal, nint, nbool, nstring;
    unsigned *out;
    int nout;
    long long every, repeat;
} Args;

static Setting parse_setting(const char *opt, const char *s, int kind)
{
    Setting st;
    const char *eq = strchr(s, '=');
    long long v;
    char vrbuf[32];
    memset(&st, 0, sizeof st);
    if (!eq || eq == s || (size_t)(eq - s) >= sizeof vrbuf) die(2, "%s %s: expected VR=VALUE", opt, s);
    memcpy(vrbuf, s, (size_t)(eq - s));
    vrbuf[eq - s] = 0;
    if (!parse_long(vrbuf, 0, 0xFFFFFFFFLL, &v)) die(2, "%s %s: the value reference must be an unsigned integer", opt, s);
    st.vr = (unsigned)v;
    if (kind == 'r' && !parse_double(eq + 1, &st.x)) die(2, "%s %s: VALUE must be a number (nan, inf allowed)", opt, s);
    if (kind == 'i' && !parse_long(eq + 1, INT_MIN, INT_MAX, &st.i)) die(2, "%s %s: VALUE must be a 32-bit integer", opt, s);
    if (kind == 'b' && !parse_long(eq + 1, 0, 1, &st.i)) die(2, "%s %s: VALUE must be 0 or 1", opt, s);
    st.s = eq + 1;
    return st;
}

static void parse_out(const char *spec, Args *a)
{
    const char *p = spec;
    int cap = 8;
    a->out = (unsigned *)malloc(sizeof(unsigned) * (size_t)cap);
    if (!a->out) die(2, "out of memory");
    while (*p) {
        char *end;
        long long v = strtoll(p, &end, 10);
        if (end == p || v < 0 || v > 0xFFFFFFFFLL || (*end && *end != ',')) die(2, "--out %s: expected VR,VR,... (unsigned integers)", spec);
        if (a->nout == cap) {
            cap *= 2;
            a->out = (unsigned *)realloc(a->out, sizeof(unsigned) * (size_t)cap);
            if (!a->out) die(2, "out of memory");
        }
        a->out[a->nout++] = (unsigned)v;
        p = *end ? end + 1 : end;
    }
}

static void push(Setting **arr, int *n, Setting s)
{
    *arr = (Setting *)realloc(*arr, sizeof(Setting) * (size_t)(*n + 1));
    if (!*arr) die(2, "out of memory");
    (*arr)[(*n)++] = s;
}

/* Defaults of the simulation mode */
static void args_init(Args *a, int argc, char **argv, const char *usage)
{
    memset(a, 0, sizeof *a);
    a->start = 0.0; a->stop = 1.0; a->step = 0.01; a->every = 1; a->repeat = 1;
    if (argc < 4) die(2, "%s", usage);
    a->dir = argv[1]; a->id = argv[2]; a->guid = argv[3];
}

/* One option of the simulation mode with its value v: 1 when it is one, else 0. */
static int sim_option(Args *a, const char *o, const char *v)
{
    if (!strcmp(o, "--start")) { if (!parse_double(v, &a->start) || !isfinite(a->start)) die(2, "--start %s: a finite number of seconds", v); }
    else if (!strcmp(o, "--stop")) { if (!parse_double(v, &a->stop) || !isfinite(a->stop)) die(2, "--stop %s: a finite number of seconds", v); }
    else if (!strcmp(o, "--step")) { if (!parse_double(v, &a->step) || !(a->step > 0) || !isfinite(a->step)) die(2, "--step %s: seconds, finite and > 0", v); }
    else if (!strcmp(o, "--real")) push(&a->reals, &a->nreal, parse_setting(o, v, 'r'));
    else if (!strcmp(o, "--int")) push(&a->ints, &a->nint, parse_setting(o, v, 'i'));
    else if (!strcmp(o, "--bool")) push(&a->bools, &a->nbool, parse_setting(o, v, 'b'));
    else if (!strcmp(o, "--string")) push(&a->strings, &a->nstring, parse_setting(o, v, 's'));
    else if (!strcmp(o, "--out")) parse_out(v, a);
    else if (!strcmp(o, "--every")) { if (!parse_long(v, 0, LLONG_MAX, &a->every)) die(2, "--every %s: an integer >= 0 (0: first and last row only)", v); }
    else if (!strcmp(o, "--repeat")) { if (!parse_long(v, 1, LLONG_MAX, &a->repeat)) die(2, "--repeat %s: an integer >= 1", v); }
    else return 0;
    return 1;
}

static void args_free(Args *a)
{
    free(a->out); free(a->reals); free(a->ints); free(a->bools); free(a->strings);
}

/* The CSV's header and rows: time, then the --out values (%.17g) */
static void print_header(const Args *a)
{
    int i;
    fputs("time", stdout);
    for (i = 0; i < a->nout; i++) printf(",r%u", a->out[i]);
    fputc('\n', stdout);
}

static void print_row(const Args *a, double t, const double *y)
{
    int i;
    print_double(t);
    for (i = 0; i < a->nout; i++) { fputc(',', stdout); print_double(y[i]); }
    fputc('\n', stdout);
}

/* The number of communication steps from start to stop: points start + k*step (no accumulated
 * rounding), the last step ending at stop. */
static long long step_count(const Args *a) { return (long long)ceil((a->stop - a->start) / a->step - 1e-9); }

static double step_end(const Args *a, long long k, long long n)
{
    return k + 1 == n ? a->stop : a->start + (double)(k + 1) * a->step;
}

/* --repeat K: the fastest repetition's seconds per step, printed to stderr */
static void report_timing(const Args *a, double best)
{
    if (a->repeat > 1 || getenv("HOST_TIMING")) fprintf(stderr, "seconds_per_step=%.6e\n", best);
}

#ifdef _WIN32
#define HOST_MAIN() \
int main(void) \
{ \
    /* Arguments as UTF-8, whatever the console's code page. */ \
    int argc, i; \
    wchar_t **wargv = CommandLineToArgvW(GetCommandLineW(), &argc); \
    char **argv; \
    if (!wargv) die(2, "cannot read the command line"); \
    argv = (char **)malloc(sizeof(char *) * (size_t)(argc + 1)); \
    if (!argv) die(2, "out of memory"); \
    for (i = 0; i < argc; i++) argv[i] = narrow(wargv[i]); \
    argv[argc] = NULL; \
    LocalFree(wargv); \
    return run_main(argc, argv); \
}
#else
#define HOST_MAIN() \
    int main(int argc, char **argv) { return run_main(argc, argv); }
#endif

#endif
