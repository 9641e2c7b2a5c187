/*
 * rocketfmu's FMU loader: the binary in binaries/linux64/<model>.so of RocketFMU and Recovery.
 *
 * pythonfmu's binary needs libpython's symbols in the process, which a C or C++ host does not
 * have (fmi2Instantiate then fails with "undefined symbol: _Py_NoneStruct").  This loader, which
 * depends on nothing but libc and libdl:
 *   - finds a usable libpython (ROCKETFMU_LIBPYTHON if set, alone; else the build interpreter's,
 *     named in resources/rocketfmu_loader.cfg, then libpython3.13 .. 3.11 on the host's library
 *     path), loads it with RTLD_GLOBAL, or uses the one already in the process (a Python host),
 *     and checks its version (>= 3.11);
 *   - loads pythonfmu's binary, <model>.pythonfmu.so next to this file, and forwards every
 *     FMI 2.0 co-simulation call to it;
 *   - repairs what pythonfmu 0.7 gets wrong for FMI hosts: log messages always carry a category
 *     (pythonfmu passes NULL for none) and are passed as data, not as a format string; errors and
 *     warnings reach the host's logger even with debug logging off; a call during which the model
 *     logged an error returns fmi2Error; pythonfmu's fmi2Fatal (a Python exception, after which
 *     its instance is unusable) becomes fmi2Error and the instance refuses every later call but
 *     fmi2FreeInstance, so the host can free it and go on.
 * If no usable Python is found, fmi2Instantiate returns NULL after logging what was searched.
 *
 * The FMI 2.0 types and signatures below are written from the FMI 2.0 standard.
 */

#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void* fmi2Component;
typedef void* fmi2ComponentEnvironment;
typedef void* fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char* fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void* (*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void*);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

/* ------------------------------------------------------------------ the real library */

typedef struct {
    void* handle;
    fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions*,
                                 fmi2Boolean, fmi2Boolean);
    void (*FreeInstance)(fmi2Component);
    fmi2Status (*SetDebugLogging)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
    fmi2Status (*EnterInitializationMode)(fmi2Component);
    fmi2Status (*ExitInitializationMode)(fmi2Component);
    fmi2Status (*Terminate)(fmi2Component);
    fmi2Status (*Reset)(fmi2Component);
    fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
    fmi2Status (*GetInteger)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
    fmi2Status (*GetBoolean)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Boolean[]);
    fmi2Status (*GetString)(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
    fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
    fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[]);
    fmi2Status (*SetBoolean)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Boolean[]);
    fmi2Status (*SetString)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
    fmi2Status (*GetFMUstate)(fmi2Component, fmi2FMUstate*);
    fmi2Status (*SetFMUstate)(fmi2Component, fmi2FMUstate);
    fmi2Status (*FreeFMUstate)(fmi2Component, fmi2FMUstate*);
    fmi2Status (*SerializedFMUstateSize)(fmi2Component, fmi2FMUstate, size_t*);
    fmi2Status (*SerializeFMUstate)(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
    fmi2Status (*DeSerializeFMUstate)(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate*);
    fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Status (*CancelStep)(fmi2Component);
    fmi2Status (*GetStatus)(fmi2Component, const fmi2StatusKind, fmi2Status*);
    fmi2Status (*GetRealStatus)(fmi2Component, const fmi2StatusKind, fmi2Real*);
    fmi2Status (*GetIntegerStatus)(fmi2Component, const fmi2StatusKind, fmi2Integer*);
    fmi2Status (*GetBooleanStatus)(fmi2Component, const fmi2StatusKind, fmi2Boolean*);
    fmi2Status (*GetStringStatus)(fmi2Component, const fmi2StatusKind, fmi2String*);
} RealFmu;

static RealFmu real;
static char searched[4096];

typedef struct {
    fmi2Component c;              /* pythonfmu's instance */
    fmi2CallbackFunctions host;   /* the host's callbacks */
    fmi2CallbackFunctions proxy;  /* ours: componentEnvironment is this record */
    char name[256];
    int host_logging;             /* the host's debug-logging switch */
    int call_error;               /* the model logged an error during the current call */
    int dead;                     /* pythonfmu reported fmi2Fatal: refuse all but FreeInstance */
    int freed;                    /* fmi2FreeInstance was called: the record stays, empty */
} Instance;

static void say(const fmi2CallbackFunctions* cb, fmi2String name, fmi2Status status, const char* fmt, ...)
{
    char buf[8192];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (cb != NULL && cb->logger != NULL)
        cb->logger(cb->componentEnvironment, name ? name : "", status,
                   status >= fmi2Error ? "logStatusError" : "logAll", "%s", buf);
    else
        fprintf(stderr, "%s: %s\n", name ? name : "rocketfmu", buf);
}

static void append_searched(const char* what)
{
    size_t n = strlen(searched);
    snprintf(searched + n, sizeof searched - n, "%s%s", n ? ", " : "", what);
}

/* Directory of this library, with a trailing '/'. */
static int own_dir(char* out, size_t size, char* own_file, size_t own_size)
{
    Dl_info info;
    if (!dladdr((void*)&own_dir, &info) || info.dli_fname == NULL) return 0;
    snprintf(own_file, own_size, "%s", info.dli_fname);
    snprintf(out, size, "%s", info.dli_fname);
    char* slash = strrchr(out, '/');
    if (slash == NULL) return 0;
    slash[1] = '\0';
    return 1;
}

/* A 'key=value' line of resources/rocketfmu_loader.cfg. */
static int cfg_value(const char* resources, const char* key, char* out, size_t size)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/rocketfmu_loader.cfg", resources);
    FILE* f = fopen(path, "r");
    if (f == NULL) return 0;
    char line[4096];
    size_t klen = strlen(key);
    int found = 0;
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, key, klen) == 0 && line[klen] == '=') {
            line[strcspn(line, "\r\n")] = '\0';
            snprintf(out, size, "%s", line + klen + 1);
            found = 1;
            break;
        }
    }
    fclose(f);
    return found;
}

/* "3.11.7 (main, ...)" -> 3, 11; 0 on failure. */
static int python_version_ok(const char* (*get_version)(void), char* found, size_t size)
{
    const char* v = get_version ? get_version() : NULL;
    int major = 0, minor = 0;
    if (v == NULL || sscanf(v, "%d.%d", &major, &minor) != 2) {
        snprintf(found, size, "unknown");
        return 0;
    }
    snprintf(found, size, "%d.%d", major, minor);
    return major > 3 || (major == 3 && minor >= 11);
}

static int load_python(const char* resources, const fmi2CallbackFunctions* cb, fmi2String name)
{
    char found[64];
    searched[0] = '\0';
    void* have = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (have != NULL) { /* a Python host: its interpreter is the one to use */
        const char* (*gv)(void) = (const char* (*)(void))dlsym(RTLD_DEFAULT, "Py_GetVersion");
        if (!python_version_ok(gv, found, sizeof found)) {
            say(cb, name, fmi2Error, "rocketfmu loader: the host's Python is %s; RocketFMU needs Python 3.11 or "
                "newer", found);
            return 0;
        }
        return 1;
    }
    char lib[4096], home[4096];
    const char* candidates[8];
    int n = 0;
    const char* forced = getenv("ROCKETFMU_LIBPYTHON");
    int have_cfg = !forced && resources && cfg_value(resources, "libpython", lib, sizeof lib);
    if (forced) candidates[n++] = forced;
    if (have_cfg) candidates[n++] = lib;
    if (!forced) {
    candidates[n++] = "libpython3.13.so.1.0";
    candidates[n++] = "libpython3.12.so.1.0";
    candidates[n++] = "libpython3.11.so.1.0";
    candidates[n++] = "libpython3.13.so";
    candidates[n++] = "libpython3.12.so";
    candidates[n++] = "libpython3.11.so";
    }
    for (int i = 0; i < n; i++) {
        append_searched(candidates[i]);
        void* h = dlopen(candidates[i], RTLD_NOW | RTLD_GLOBAL);
        if (h == NULL) continue;
        const char* (*gv)(void) = (const char* (*)(void))dlsym(h, "Py_GetVersion");
        if (!python_version_ok(gv, found, sizeof found)) {
            char note[128];
            snprintf(note, sizeof note, "(found Python %s, too old)", found);
            append_searched(note);
            dlclose(h);
            continue;
        }
        /* The build interpreter's library: its standard library is under its prefix. */
        if (have_cfg && i == 0 && getenv("PYTHONHOME") == NULL && cfg_value(resources, "pythonhome", home,
                                                                                sizeof home))
            setenv("PYTHONHOME", home, 0);
        return 1;
    }
    say(cb, name, fmi2Error, "rocketfmu loader: no usable Python 3.11+ library (libpython) found; searched: %s. "
        "Install Python 3.11 or newer with its shared library (e.g. Debian's libpython3.11), or put its folder "
        "on LD_LIBRARY_PATH", searched);
    return 0;
}

#define BIND(field, sym)                                                                        \
    do {                                                                                         \
        *(void**)(&real.field) = dlsym(real.handle, sym);                                        \
        if (real.field == NULL) {                                                                \
            say(cb, name, fmi2Error, "rocketfmu loader: %s lacks %s", path, sym);                \
            return 0;                                                                            \
        }                                                                                        \
    } while (0)

static int load_real(const fmi2CallbackFunctions* cb, fmi2String name)
{
    if (real.handle != NULL) return 1;
    char dir[4096], own[4096], path[4200];
    if (!own_dir(dir, sizeof dir, own, sizeof own)) {
        say(cb, name, fmi2Error, "rocketfmu loader: cannot tell where its own library is");
        return 0;
    }
    /* <dir>/<model>.so -> <dir>/<model>.pythonfmu.so */
    snprintf(path, sizeof path, "%s", own);
    char* dot = strrchr(path, '.');
    if (dot == NULL) return 0;
    snprintf(dot, sizeof path - (size_t)(dot - path), ".pythonfmu.so");
    setenv("ROCKETFMU_LOADER", "1", 1); /* the slaves report errors by log message, never by exception */
    real.handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (real.handle == NULL) {
        say(cb, name, fmi2Error, "rocketfmu loader: cannot load pythonfmu's library %s: %s", path, dlerror());
        return 0;
    }
    BIND(Instantiate, "fmi2Instantiate");
    BIND(FreeInstance, "fmi2FreeInstance");
    BIND(SetDebugLogging, "fmi2SetDebugLogging");
    BIND(SetupExperiment, "fmi2SetupExperiment");
    BIND(EnterInitializationMode, "fmi2EnterInitializationMode");
    BIND(ExitInitializationMode, "fmi2ExitInitializationMode");
    BIND(Terminate, "fmi2Terminate");
    BIND(Reset, "fmi2Reset");
    BIND(GetReal, "fmi2GetReal");
    BIND(GetInteger, "fmi2GetInteger");
    BIND(GetBoolean, "fmi2GetBoolean");
    BIND(GetString, "fmi2GetString");
    BIND(SetReal, "fmi2SetReal");
    BIND(SetInteger, "fmi2SetInteger");
    BIND(SetBoolean, "fmi2SetBoolean");
    BIND(SetString, "fmi2SetString");
    BIND(GetFMUstate, "fmi2GetFMUstate");
    BIND(SetFMUstate, "fmi2SetFMUstate");
    BIND(FreeFMUstate, "fmi2FreeFMUstate");
    BIND(SerializedFMUstateSize, "fmi2SerializedFMUstateSize");
    BIND(SerializeFMUstate, "fmi2SerializeFMUstate");
    BIND(DeSerializeFMUstate, "fmi2DeSerializeFMUstate");
    BIND(DoStep, "fmi2DoStep");
    BIND(CancelStep, "fmi2CancelStep");
    BIND(GetStatus, "fmi2GetStatus");
    BIND(GetRealStatus, "fmi2GetRealStatus");
    BIND(GetIntegerStatus, "fmi2GetIntegerStatus");
    BIND(GetBooleanStatus, "fmi2GetBooleanStatus");
    BIND(GetStringStatus, "fmi2GetStringStatus");
    return 1;
}

/* ------------------------------------------------------------------ logging and statuses */

static void proxy_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                         fmi2String message, ...)
{
    Instance* I = (Instance*)env;
    if (I == NULL || I->freed) return; /* freed (see fmi2FreeInstance): nobody to tell */
    if (status >= fmi2Error) I->call_error = 1;
    if (!(I->host_logging || status >= fmi2Warning) || I->host.logger == NULL) return;
    const char* cat = category;
    if (cat == NULL || cat[0] == '\0')
        cat = status >= fmi2Error ? "logStatusError" : (status == fmi2Warning ? "logStatusWarning" : "logAll");
    /* pythonfmu passes the message itself as the format: pass it as data. */
    I->host.logger(I->host.componentEnvironment, instance ? instance : I->name, status, cat, "%s",
                   message ? message : "");
}

static fmi2Status finish(Instance* I, fmi2Status s)
{
    if (s == fmi2Fatal) { /* a Python exception escaped: pythonfmu's instance cannot be used again */
        I->dead = 1;
        return fmi2Error;
    }
    if (I->call_error && (s == fmi2OK || s == fmi2Warning)) return fmi2Error;
    return s;
}

#define ENTER(c)                                                                                \
    Instance* I = (Instance*)(c);                                                                \
    if (I == NULL) return fmi2Error;                                                             \
    if (I->dead) {                                                                               \
        say(&I->host, I->name, fmi2Error, "rocketfmu loader: this instance failed earlier; free it " \
            "(fmi2FreeInstance) and instantiate a new one");                                     \
        return fmi2Error;                                                                        \
    }                                                                                            \
    I->call_error = 0

/* ------------------------------------------------------------------ the FMI functions */

EXPORT const char* fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char* fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn)
{
    char resources[4096] = "";
    if (fmuResourceLocation != NULL) {
        const char* p = fmuResourceLocation;
        if (strncmp(p, "file://", 7) == 0) p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
        /* decode %XX escapes (spaces in paths) */
        size_t j = 0;
        for (size_t i = 0; p[i] && j + 1 < sizeof resources; i++) {
            if (p[i] == '%' && p[i + 1] && p[i + 2]) {
                char hex[3] = {p[i + 1], p[i + 2], 0};
                resources[j++] = (char)strtol(hex, NULL, 16);
                i += 2;
            } else {
                resources[j++] = p[i];
            }
        }
        resources[j] = '\0';
    }
    if (!load_python(resources, functions, instanceName) || !load_real(functions, instanceName)) return NULL;
    Instance* I = (Instance*)calloc(1, sizeof(Instance));
    if (I == NULL) return NULL;
    if (functions != NULL) I->host = *functions;
    snprintf(I->name, sizeof I->name, "%s", instanceName ? instanceName : "");
    I->host_logging = loggingOn ? 1 : 0;
    I->proxy = I->host;
    I->proxy.logger = proxy_logger;
    I->proxy.componentEnvironment = I;
    /* Logging on inside: the proxy decides what reaches the host. */
    I->c = real.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &I->proxy, visible, 1);
    if (I->c == NULL) {
        say(functions, instanceName, fmi2Error, "rocketfmu loader: the model could not be instantiated (see the "
            "messages above)");
        free(I);
        return NULL;
    }
    return I;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    Instance* I = (Instance*)c;
    if (I == NULL) return;
    if (I->c != NULL) real.FreeInstance(I->c);
    /* The record is kept, emptied, not freed: pythonfmu's Python slave can outlive its C++ instance
     * (a reference cycle freed later by Python's garbage collector, at the latest at exit) and
     * still reach our logger with this record as its environment.  Freeing it here let such a
     * late call write into freed memory ("corrupted double-linked list" at a host's exit).  A few
     * hundred bytes per instance a process frees. */
    I->c = NULL;
    I->dead = 1;
    I->freed = 1;
    I->host.logger = NULL;
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String cats[])
{
    Instance* I = (Instance*)c;
    if (I == NULL) return fmi2Error;
    I->host_logging = loggingOn ? 1 : 0;
    (void)n;
    (void)cats;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stopDefined, fmi2Real stop)
{
    ENTER(c);
    return finish(I, real.SetupExperiment(I->c, tolDefined, tol, start, stopDefined, stop));
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ENTER(c);
    return finish(I, real.EnterInitializationMode(I->c));
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ENTER(c);
    fmi2Status s = finish(I, real.ExitInitializationMode(I->c));
    if (s >= fmi2Error) I->dead = 1; /* no model to step: only fmi2FreeInstance (or fmi2Reset) makes sense */
    return s;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) { ENTER(c); return finish(I, real.Terminate(I->c)); }

EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    Instance* I = (Instance*)c;
    if (I == NULL) return fmi2Error;
    if (I->dead) return fmi2Error;
    I->call_error = 0;
    return finish(I, real.Reset(I->c));
}

#define GETSET(fn, T)                                                                          \
    EXPORT fmi2Status fmi2##fn(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[]) \
    {                                                                                          \
        ENTER(c);                                                                              \
        return finish(I, real.fn(I->c, vr, n, v));                                             \
    }

GETSET(GetReal, fmi2Real)
GETSET(GetInteger, fmi2Integer)
GETSET(GetBoolean, fmi2Boolean)
GETSET(GetString, fmi2String)
GETSET(SetReal, const fmi2Real)
GETSET(SetInteger, const fmi2Integer)
GETSET(SetBoolean, const fmi2Boolean)
GETSET(SetString, const fmi2String)

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* s) { ENTER(c); return finish(I, real.GetFMUstate(I->c, s)); }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { ENTER(c); return finish(I, real.SetFMUstate(I->c, s)); }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* s) { ENTER(c); return finish(I, real.FreeFMUstate(I->c, s)); }

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t* size)
{
    ENTER(c);
    return finish(I, real.SerializedFMUstateSize(I->c, s, size));
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size)
{
    ENTER(c);
    return finish(I, real.SerializeFMUstate(I->c, s, b, size));
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate* s)
{
    ENTER(c);
    return finish(I, real.DeSerializeFMUstate(I->c, b, size, s));
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                               fmi2Real dz[])
{
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return fmi2Error; /* providesDirectionalDerivative is false */
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real value[])
{
    (void)c; (void)vr; (void)n; (void)order; (void)value;
    return fmi2Error; /* canInterpolateInputs is false */
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real value[])
{
    (void)c; (void)vr; (void)n; (void)order; (void)value;
    return fmi2Error; /* maxOutputDerivativeOrder is 0 */
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior)
{
    ENTER(c);
    return finish(I, real.DoStep(I->c, t, h, noPrior));
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { ENTER(c); return finish(I, real.CancelStep(I->c)); }

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status* v) { ENTER(c); return finish(I, real.GetStatus(I->c, k, v)); }
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real* v) { ENTER(c); return finish(I, real.GetRealStatus(I->c, k, v)); }
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer* v) { ENTER(c); return finish(I, real.GetIntegerStatus(I->c, k, v)); }
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean* v) { ENTER(c); return finish(I, real.GetBooleanStatus(I->c, k, v)); }
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String* v) { ENTER(c); return finish(I, real.GetStringStatus(I->c, k, v)); }
