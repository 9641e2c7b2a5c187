/*
 * The FMI 2.0 Co-Simulation and Model Exchange API over model.h: the state machines, argument
 * checks, logging, FMU states and their serialization.  One file serves every native FMU
 * (RocketFMU, Recovery): the model file linked with it supplies the physics.  Plain C99, no global
 * mutable state.
 *
 * State machine (FMI 2.0.4, section 4.2.4): instantiated -> initializationMode -> stepComplete
 * <-> (doStep) -> stepFailed (doStep returned fmi2Discard) / terminated (fmi2Terminate); error
 * after any call that returns fmi2Error (a call in a wrong state included: the standard says the
 * simulation cannot go on after fmi2Error), fatal after fmi2Fatal.  From error: fmi2Reset,
 * fmi2SetFMUstate (back to a saved state), fmi2FreeInstance, getters to inspect.  doStep is
 * synchronous: stepInProgress and stepCanceled never occur (fmi2CancelStep is refused).
 * fmi2FreeInstance is accepted in every state (also fatal): freeing can do no harm.
 *
 * Model Exchange (FMI 2.0.4, section 3.2.3): instantiated -> initializationMode -> eventMode
 * (fmi2ExitInitializationMode) <-> continuousTimeMode (fmi2EnterContinuousTimeMode,
 * fmi2EnterEventMode) -> terminated; error and fatal as above.  An instance is of the type it was
 * instantiated as: the other type's calls are refused (their states never occur in it), and an FMU
 * state of the other type is not restored into it.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"
#include "resources.h"

/* ---- states ---- */
typedef enum {
    S_INSTANTIATED = 1 << 0,
    S_INIT = 1 << 1,
    S_STEP_COMPLETE = 1 << 2,
    S_STEP_FAILED = 1 << 3,
    S_TERMINATED = 1 << 4,
    S_ERROR = 1 << 5,
    S_FATAL = 1 << 6,
    S_EVENT = 1 << 7, /* Model Exchange's eventMode */
    S_CONT = 1 << 8   /* Model Exchange's continuousTimeMode */
} FmiState;

static const char *const STATE_NAMES[] = {"instantiated", "initializationMode", "stepComplete", "stepFailed",
                                          "terminated", "error", "fatal", "eventMode", "continuousTimeMode"};
#define N_STATES 9

/* Where each call is allowed (the standards' tables; no stepInProgress/stepCanceled here).  The
 * common calls' masks hold both types' states: an instance only ever is in its own type's. */
#define M_NOT_FATAL (S_INSTANTIATED | S_INIT | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR | S_EVENT | S_CONT)
#define M_DEBUG_LOGGING M_NOT_FATAL
#define M_RESET M_NOT_FATAL
#define M_FMU_STATE M_NOT_FATAL
#define M_SETUP S_INSTANTIATED
#define M_ENTER_INIT S_INSTANTIATED
#define M_EXIT_INIT S_INIT
#define M_TERMINATE (S_STEP_COMPLETE | S_STEP_FAILED | S_EVENT | S_CONT)
#define M_GET (S_INIT | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR | S_EVENT | S_CONT)
#define M_SET (S_INSTANTIATED | S_INIT | S_STEP_COMPLETE | S_EVENT | S_CONT)
#define M_DO_STEP S_STEP_COMPLETE
#define M_STATUS (S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED)
/* Model Exchange */
#define M_ENTER_EVENT (S_EVENT | S_CONT)
#define M_NEW_DISCRETE S_EVENT
#define M_ENTER_CONT S_EVENT
#define M_COMPLETED S_CONT
#define M_SET_TIME (S_EVENT | S_CONT)
#define M_SET_STATES S_CONT
#define M_GET_ME (S_EVENT | S_CONT | S_TERMINATED | S_ERROR)
#define M_NOMINALS (S_INSTANTIATED | S_EVENT | S_CONT | S_TERMINATED | S_ERROR)

/* ---- log categories (modelDescription.xml's LogCategories) ---- */
static const char *const CATEGORIES[] = {"logEvents", "logStatusWarning", "logStatusError", "logAll"};
#define N_CATEGORIES 4
#define CAT_ALL_BIT (1u << 3)
#define CAT_EVERY ((1u << N_CATEGORIES) - 1u)

typedef struct {
    fmi2CallbackFunctions cb; /* a copy: the host's struct need not outlive the call */
    int host_memory;          /* 1: cb.allocateMemory/freeMemory in use, else calloc/free */
    char *name;
    RkLogger lg; /* lg.ctx = this instance; the model keeps &lg */
    void *model;
    unsigned categories, categories_at_instantiation;
    FmiState state;
    int me; /* 1: instantiated as fmi2ModelExchange */
    int initialized;
    double time_s, start_time_s, stop_time_s, tolerance;
    int stop_defined, tolerance_defined;
} Inst;

/* ---- memory: the host's functions when it gives both (FMI 2.0 asks the FMU to use them), else
 * calloc/free (a host passing NULL would otherwise get no FMU at all).  The models allocate their
 * own blocks with calloc: model.h passes no allocator. ---- */
static void *mem_alloc(const Inst *c, size_t n) {
    void *p = c->host_memory ? c->cb.allocateMemory(n, 1) : calloc(n, 1);
    if (p) memset(p, 0, n);
    return p;
}

static void mem_free(const Inst *c, void *p) {
    if (!p) return;
    if (c->host_memory) c->cb.freeMemory(p);
    else free(p);
}

/* ---- logging ---- */
static int category_index(const char *category) {
    int i;
    for (i = 0; category && i < N_CATEGORIES; i++)
        if (strcmp(category, CATEGORIES[i]) == 0) return i;
    return -1;
}

static void api_log(void *ctx, int status, const char *category, const char *message) {
    Inst *c = (Inst *)ctx;
    int k;
    if (!c || !c->cb.logger) return;
    /* Errors and warnings always reach the host; other messages when their category is on. */
    if (status < RK_WARNING) {
        k = category_index(category);
        if (!(c->categories & CAT_ALL_BIT) && (k < 0 || !(c->categories & (1u << k)))) return;
    }
    /* The host's logger is printf-like (its 5th argument is a format string): a message may hold
     * '%' (a folder "50%", a URI's %20), which as a format would read arguments that are not
     * there.  So the message is always the argument of a "%s" format. */
    c->cb.logger(c->cb.componentEnvironment, c->name ? c->name : "?", (fmi2Status)status,
                 category ? category : "logAll", "%s", message);
}

void rk_logf(const RkLogger *lg, int status, const char *category, const char *fmt, ...) {
    char small[1024];
    char *msg = small;
    int n;
    va_list ap, ap2;
    if (!lg || !lg->log) return;
    va_start(ap, fmt);
    va_copy(ap2, ap);
    n = vsnprintf(small, sizeof small, fmt, ap);
    va_end(ap);
    if (n >= (int)sizeof small) { /* a long message: format it again into a block of its size */
        msg = (char *)malloc((size_t)n + 1);
        if (msg) vsnprintf(msg, (size_t)n + 1, fmt, ap2);
        else msg = small; /* truncated rather than lost */
    }
    va_end(ap2);
    if (n < 0) snprintf(small, sizeof small, "(unprintable message: %s)", fmt);
    lg->log(lg->ctx, status, category, msg);
    if (msg != small) free(msg);
}

#define LOG_ERR(c, ...) rk_logf(&(c)->lg, RK_ERROR, "logStatusError", __VA_ARGS__)

static const char *state_name(FmiState s) {
    int i;
    for (i = 0; i < N_STATES; i++)
        if (s == (FmiState)(1 << i)) return STATE_NAMES[i];
    return "unknown";
}

static void mask_names(unsigned mask, char *buf, size_t n) {
    int i;
    size_t used = 0;
    buf[0] = '\0';
    for (i = 0; i < N_STATES; i++) {
        if (mask & (1u << i)) {
            int w = snprintf(buf + used, n - used, "%s%s", used ? ", " : "", STATE_NAMES[i]);
            if (w < 0 || (size_t)w >= n - used) break;
            used += (size_t)w;
        }
    }
}

/* A status as the instance's new state: fmi2Error -> error, fmi2Fatal -> fatal. */
static fmi2Status finish(Inst *c, int status) {
    if (status >= RK_FATAL) {
        c->state = S_FATAL;
        return fmi2Fatal;
    }
    if (status == RK_ERROR) {
        c->state = S_ERROR;
        return fmi2Error;
    }
    return (fmi2Status)status;
}

static fmi2Status refuse_state(Inst *c, const char *fn, unsigned mask) {
    char allowed[160];
    mask_names(mask, allowed, sizeof allowed);
    LOG_ERR(c, "%s: not allowed in state %s (allowed in: %s)", fn, state_name(c->state), allowed);
    if (c->state != S_FATAL) c->state = S_ERROR;
    return fmi2Error;
}

static fmi2Status refuse_null(Inst *c, const char *fn, const char *arg, size_t n) {
    LOG_ERR(c, "%s: %s is NULL with %lu values to transfer", fn, arg, (unsigned long)n);
    return finish(c, RK_ERROR);
}

#define BEGIN(fn, mask)                                                    \
    Inst *c = (Inst *)comp;                                                \
    if (!c) return fmi2Error;                                              \
    if (!(c->state & (mask))) return refuse_state(c, fn, (mask))

static void fmt_d(double x, char *buf) { rk_format_double(x, buf, 32); }

/* ---- common functions ---- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    unsigned bits = 0;
    size_t i;
    BEGIN("fmi2SetDebugLogging", M_DEBUG_LOGGING);
    if (nCategories > 0 && !categories) return refuse_null(c, "fmi2SetDebugLogging", "categories", nCategories);
    for (i = 0; i < nCategories; i++) {
        int k = category_index(categories[i]);
        if (k < 0) {
            LOG_ERR(c, "fmi2SetDebugLogging: unknown log category '%s' (known: logEvents, logStatusWarning, "
                       "logStatusError, logAll)", categories[i] ? categories[i] : "(NULL)");
            return finish(c, RK_ERROR);
        }
        bits |= 1u << k;
    }
    if (nCategories == 0) bits = CAT_EVERY;
    if (loggingOn) c->categories = (nCategories == 0) ? CAT_EVERY : bits;
    else c->categories &= ~bits;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Inst tmp, *c = NULL;
    RkRes *res = NULL;
    char *path = NULL, why[1200];
    const char *v;
    size_t name_len;
    (void)visible;
    if (!functions) return NULL; /* no logger to say why */
    /* A stack instance logs until the real one exists. */
    memset(&tmp, 0, sizeof tmp);
    tmp.cb = *functions;
    tmp.name = (char *)(instanceName ? instanceName : "?");
    tmp.lg.log = api_log;
    tmp.lg.ctx = &tmp;
    tmp.state = S_INSTANTIATED;
    if (!instanceName || !*instanceName) {
        LOG_ERR(&tmp, "fmi2Instantiate: instanceName is %s; FMI 2.0 requires a non-empty name",
                instanceName ? "empty" : "NULL");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        LOG_ERR(&tmp, "fmi2Instantiate: fmuType = %d refused: must be fmi2ModelExchange (%d) or fmi2CoSimulation (%d)",
                (int)fmuType, (int)fmi2ModelExchange, (int)fmi2CoSimulation);
        return NULL;
    }
    if (!fmuGUID) {
        LOG_ERR(&tmp, "fmi2Instantiate: fmuGUID is NULL; it must be the guid of modelDescription.xml");
        return NULL;
    }
#ifdef _WIN32
    path = rk_uri_to_path(fmuResourceLocation, 1, why, sizeof why);
#else
    path = rk_uri_to_path(fmuResourceLocation, 0, why, sizeof why);
#endif
    if (!path) {
        LOG_ERR(&tmp, "fmi2Instantiate: fmuResourceLocation: %s; it must be a file: URI of the unpacked FMU's "
                      "resources folder", why);
        return NULL;
    }
    if (!rk_is_dir(path)) {
        LOG_ERR(&tmp, "fmi2Instantiate: fmuResourceLocation '%s': the folder '%s' does not exist or is not a folder",
                fmuResourceLocation, path);
        goto fail;
    }
    res = rk_res_load(path, &tmp.lg);
    if (!res) {
        LOG_ERR(&tmp, "fmi2Instantiate: cannot read the resources of '%s'", fmuResourceLocation);
        goto fail;
    }
    v = rk_res_get(res, "guid");
    if (!v || strcmp(v, fmuGUID) != 0) {
        LOG_ERR(&tmp, "fmi2Instantiate: fmuGUID '%s' differs from this FMU's guid '%s' (%s/%s): the "
                      "modelDescription.xml and the resources come from different builds",
                fmuGUID, v ? v : "(missing)", path, RK_RESOURCES_FILE);
        goto fail;
    }
    v = rk_res_get(res, "interface");
    if (!v || strcmp(v, model_interface) != 0) {
        LOG_ERR(&tmp, "fmi2Instantiate: %s/%s: interface '%s' differs from the binary's '%s': resources "
                      "written for another build", path, RK_RESOURCES_FILE, v ? v : "(missing)", model_interface);
        goto fail;
    }
    rk_res_free(res);
    res = NULL;

    tmp.host_memory = functions->allocateMemory && functions->freeMemory;
    c = (Inst *)mem_alloc(&tmp, sizeof(Inst));
    name_len = strlen(instanceName);
    if (!c || !(c->name = (char *)mem_alloc(&tmp, name_len + 1))) {
        LOG_ERR(&tmp, "fmi2Instantiate: out of memory");
        if (c) mem_free(&tmp, c);
        c = NULL;
        goto fail;
    }
    memcpy(c->name, instanceName, name_len + 1);
    c->cb = *functions;
    c->host_memory = tmp.host_memory;
    c->lg.log = api_log;
    c->lg.ctx = c;
    c->categories = c->categories_at_instantiation = loggingOn ? CAT_EVERY : 0u;
    c->state = S_INSTANTIATED;
    c->me = fmuType == fmi2ModelExchange;
    c->model = model_new(path, &c->lg);
    if (!c->model) {
        LOG_ERR(c, "fmi2Instantiate: the model could not be made from '%s'", path);
        mem_free(c, c->name);
        mem_free(c, c);
        c = NULL;
    }
fail:
    rk_res_free(res);
    free(path);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Inst *c = (Inst *)comp;
    if (!c) return;
    model_free(c->model);
    mem_free(c, c->name);
    mem_free(c, c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    char a[32], b[32];
    BEGIN("fmi2SetupExperiment", M_SETUP);
    fmt_d(startTime, a);
    fmt_d(stopTime, b);
    if (!isfinite(startTime)) {
        LOG_ERR(c, "fmi2SetupExperiment: startTime = %s must be finite", a);
        return finish(c, RK_ERROR);
    }
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime)) {
        LOG_ERR(c, "fmi2SetupExperiment: stopTime = %s must be finite and >= startTime = %s", b, a);
        return finish(c, RK_ERROR);
    }
    c->tolerance_defined = toleranceDefined ? 1 : 0;
    c->tolerance = tolerance; /* the models take fixed or own-controlled steps: not used */
    c->start_time_s = startTime;
    c->time_s = startTime;
    c->stop_defined = stopTimeDefined ? 1 : 0;
    c->stop_time_s = stopTimeDefined ? stopTime : 0.0;
    return finish(c, model_setup(c->model, startTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    BEGIN("fmi2EnterInitializationMode", M_ENTER_INIT);
    c->state = S_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    int s;
    BEGIN("fmi2ExitInitializationMode", M_EXIT_INIT);
    s = model_exit_init(c->model);
    if (s <= RK_WARNING && c->me) {
        int s2 = model_me_begin(c->model);
        if (s2 > s) s = s2;
    }
    if (s <= RK_WARNING) {
        c->state = c->me ? S_EVENT : S_STEP_COMPLETE;
        c->initialized = 1;
        return (fmi2Status)s;
    }
    if (s == RK_DISCARD) s = RK_ERROR; /* no retry exists for initialization */
    return finish(c, s);
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    BEGIN("fmi2Terminate", M_TERMINATE);
    c->state = S_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    int s;
    BEGIN("fmi2Reset", M_RESET);
    s = model_reset(c->model);
    if (s >= RK_ERROR) return finish(c, s);
    c->state = S_INSTANTIATED;
    c->initialized = 0;
    c->time_s = c->start_time_s = c->stop_time_s = c->tolerance = 0.0;
    c->stop_defined = c->tolerance_defined = 0;
    c->categories = c->categories_at_instantiation;
    return (fmi2Status)s;
}

/* ---- getters and setters ---- */
#define GETTER(NAME, CTYPE, MODEL_FN)                                                      \
    fmi2Status NAME(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, CTYPE value[]) { \
        size_t i;                                                                          \
        int worst = RK_OK, s;                                                              \
        BEGIN(#NAME, M_GET);                                                               \
        if (nvr > 0 && !vr) return refuse_null(c, #NAME, "vr", nvr);                       \
        if (nvr > 0 && !value) return refuse_null(c, #NAME, "value", nvr);                 \
        for (i = 0; i < nvr; i++) {                                                        \
            s = MODEL_FN(c->model, vr[i], &value[i]);                                      \
            if (s > worst) worst = s;                                                      \
            if (s >= RK_ERROR) break;                                                      \
        }                                                                                  \
        return finish(c, worst);                                                           \
    }

GETTER(fmi2GetReal, fmi2Real, model_get_real)
GETTER(fmi2GetInteger, fmi2Integer, model_get_integer)
GETTER(fmi2GetBoolean, fmi2Boolean, model_get_boolean) /* fmi2Boolean is int */

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    size_t i;
    int worst = RK_OK, s;
    BEGIN("fmi2GetString", M_GET);
    if (nvr > 0 && !vr) return refuse_null(c, "fmi2GetString", "vr", nvr);
    if (nvr > 0 && !value) return refuse_null(c, "fmi2GetString", "value", nvr);
    for (i = 0; i < nvr; i++) {
        const char *v = NULL;
        s = model_get_string(c->model, vr[i], &v);
        value[i] = v;
        if (s > worst) worst = s;
        if (s >= RK_ERROR) break;
    }
    return finish(c, worst);
}

#define SETTER(NAME, CTYPE, MODEL_FN, CONV)                                                \
    fmi2Status NAME(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const CTYPE value[]) { \
        size_t i;                                                                          \
        int worst = RK_OK, s;                                                              \
        BEGIN(#NAME, M_SET);                                                               \
        if (nvr > 0 && !vr) return refuse_null(c, #NAME, "vr", nvr);                       \
        if (nvr > 0 && !value) return refuse_null(c, #NAME, "value", nvr);                 \
        for (i = 0; i < nvr; i++) {                                                        \
            s = MODEL_FN(c->model, vr[i], CONV(value[i]), c->initialized);                 \
            if (s > worst) worst = s;                                                      \
            if (s >= RK_ERROR) break;                                                      \
        }                                                                                  \
        return finish(c, worst);                                                           \
    }

#define AS_IS(x) (x)
#define AS_BOOL(x) ((x) != fmi2False)

SETTER(fmi2SetReal, fmi2Real, model_set_real, AS_IS)
SETTER(fmi2SetInteger, fmi2Integer, model_set_integer, AS_IS)
SETTER(fmi2SetBoolean, fmi2Boolean, model_set_boolean, AS_BOOL)

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    size_t i;
    int worst = RK_OK, s;
    BEGIN("fmi2SetString", M_SET);
    if (nvr > 0 && !vr) return refuse_null(c, "fmi2SetString", "vr", nvr);
    if (nvr > 0 && !value) return refuse_null(c, "fmi2SetString", "value", nvr);
    for (i = 0; i < nvr; i++) {
        if (!value[i]) {
            LOG_ERR(c, "fmi2SetString: value[%lu] (valueReference %u) is NULL", (unsigned long)i, vr[i]);
            return finish(c, RK_ERROR);
        }
        s = model_set_string(c->model, vr[i], value[i], c->initialized);
        if (s > worst) worst = s;
        if (s >= RK_ERROR) break;
    }
    return finish(c, worst);
}

/* ---- FMU states ----
 * In memory: a Snap (the API's data + the model's bytes).  Serialized: a 96-byte header (magic,
 * format version, the interface hash, the payload's byte count and FNV-1a 64 checksum) and the
 * payload (ApiData, then the model's bytes), in the writing machine's byte order: a state is read
 * back by the same binary. */
#define SNAP_MAGIC 0x524b534e41503031ull /* "RKSNAP01" */
#define SER_MAGIC "RKFMI2S"             /* + NUL: 8 bytes */
#define SER_VERSION 1u
#define SER_IFACE_LEN 64
#define SER_HEADER (8 + 4 + 4 + SER_IFACE_LEN + 8 + 8)

typedef struct {
    int32_t fmi_state, initialized, stop_defined, tolerance_defined;
    double time_s, start_time_s, stop_time_s, tolerance;
} ApiData; /* 48 bytes, no padding */

typedef struct {
    uint64_t magic;
    ApiData api;
    uint64_t model_size;
    unsigned char model[]; /* model_size bytes */
} Snap;

static uint64_t fnv1a64(const unsigned char *p, size_t n) {
    uint64_t h = 0xcbf29ce484222325ull;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

/* model_interface in SER_IFACE_LEN bytes, zero-padded (a sha256 in hex fills them exactly). */
static void iface_bytes(char out[SER_IFACE_LEN]) {
    size_t n = strlen(model_interface);
    memset(out, 0, SER_IFACE_LEN);
    memcpy(out, model_interface, n < SER_IFACE_LEN ? n : SER_IFACE_LEN);
}

static int valid_fmi_state(int32_t s) {
    return s == S_INSTANTIATED || s == S_INIT || s == S_STEP_COMPLETE || s == S_STEP_FAILED || s == S_TERMINATED
           || s == S_ERROR || s == S_EVENT || s == S_CONT;
}

/* A state of the other interface type (saved by a CS instance into an ME one, or back) */
static int other_type_state(const Inst *c, int32_t s) {
    return c->me ? (s == S_STEP_COMPLETE || s == S_STEP_FAILED) : (s == S_EVENT || s == S_CONT);
}

/* *slot reused when it holds a Snap of the same size, else a new one. */
static Snap *snap_for(Inst *c, fmi2FMUstate *slot, size_t model_size, const char *fn) {
    Snap *s = (Snap *)*slot;
    if (s) {
        if (s->magic != SNAP_MAGIC) {
            LOG_ERR(c, "%s: *FMUstate is not NULL and not a state of this FMU", fn);
            return NULL;
        }
        if (s->model_size == model_size) return s;
        mem_free(c, s);
        *slot = NULL;
    }
    s = (Snap *)mem_alloc(c, sizeof(Snap) + model_size);
    if (!s) {
        LOG_ERR(c, "%s: out of memory for a state of %lu bytes", fn, (unsigned long)(sizeof(Snap) + model_size));
        return NULL;
    }
    s->magic = SNAP_MAGIC;
    s->model_size = model_size;
    *slot = s;
    return s;
}

static int check_snap(Inst *c, const Snap *s, const char *fn) {
    if (!s) {
        LOG_ERR(c, "%s: FMUstate is NULL", fn);
        return 0;
    }
    if (s->magic != SNAP_MAGIC) {
        LOG_ERR(c, "%s: FMUstate is not a state of this FMU", fn);
        return 0;
    }
    return 1;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    Snap *s;
    size_t n;
    int st;
    BEGIN("fmi2GetFMUstate", M_FMU_STATE);
    if (!FMUstate) return refuse_null(c, "fmi2GetFMUstate", "FMUstate", 1);
    n = model_state_size(c->model);
    s = snap_for(c, FMUstate, n, "fmi2GetFMUstate");
    if (!s) return finish(c, RK_ERROR);
    st = model_get_state(c->model, s->model);
    if (st >= RK_ERROR) return finish(c, st);
    s->api.fmi_state = (int32_t)c->state;
    s->api.initialized = c->initialized;
    s->api.stop_defined = c->stop_defined;
    s->api.tolerance_defined = c->tolerance_defined;
    s->api.time_s = c->time_s;
    s->api.start_time_s = c->start_time_s;
    s->api.stop_time_s = c->stop_time_s;
    s->api.tolerance = c->tolerance;
    return (fmi2Status)st;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    const Snap *s = (const Snap *)FMUstate;
    int st;
    BEGIN("fmi2SetFMUstate", M_FMU_STATE);
    if (!check_snap(c, s, "fmi2SetFMUstate")) return finish(c, RK_ERROR);
    if (other_type_state(c, s->api.fmi_state)) {
        LOG_ERR(c, "fmi2SetFMUstate: the state was saved in state %s of a %s instance; this instance is %s",
                state_name((FmiState)s->api.fmi_state), c->me ? "Co-Simulation" : "Model Exchange",
                c->me ? "Model Exchange" : "Co-Simulation");
        return finish(c, RK_ERROR);
    }
    if (s->model_size != model_state_size(c->model)) {
        LOG_ERR(c, "fmi2SetFMUstate: the state holds %lu model bytes, this model has %lu",
                (unsigned long)s->model_size, (unsigned long)model_state_size(c->model));
        return finish(c, RK_ERROR);
    }
    st = model_set_state(c->model, s->model);
    if (st >= RK_ERROR) return finish(c, st);
    c->state = (FmiState)s->api.fmi_state;
    c->initialized = s->api.initialized;
    c->stop_defined = s->api.stop_defined;
    c->tolerance_defined = s->api.tolerance_defined;
    c->time_s = s->api.time_s;
    c->start_time_s = s->api.start_time_s;
    c->stop_time_s = s->api.stop_time_s;
    c->tolerance = s->api.tolerance;
    return (fmi2Status)st;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2FreeFMUstate", M_FMU_STATE);
    if (!FMUstate || !*FMUstate) return fmi2OK;
    if (((Snap *)*FMUstate)->magic != SNAP_MAGIC) {
        LOG_ERR(c, "fmi2FreeFMUstate: *FMUstate is not a state of this FMU");
        return finish(c, RK_ERROR);
    }
    ((Snap *)*FMUstate)->magic = 0; /* a second free of the same pointer is then refused, not a crash */
    mem_free(c, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

static size_t serialized_size(const Snap *s) { return SER_HEADER + sizeof(ApiData) + (size_t)s->model_size; }

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN("fmi2SerializedFMUstateSize", M_FMU_STATE);
    if (!size) return refuse_null(c, "fmi2SerializedFMUstateSize", "size", 1);
    if (!check_snap(c, (const Snap *)FMUstate, "fmi2SerializedFMUstateSize")) return finish(c, RK_ERROR);
    *size = serialized_size((const Snap *)FMUstate);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    const Snap *s = (const Snap *)FMUstate;
    unsigned char *p = (unsigned char *)serializedState;
    uint32_t u32;
    uint64_t payload, sum;
    char iface[SER_IFACE_LEN];
    BEGIN("fmi2SerializeFMUstate", M_FMU_STATE);
    if (!check_snap(c, s, "fmi2SerializeFMUstate")) return finish(c, RK_ERROR);
    if (!p) return refuse_null(c, "fmi2SerializeFMUstate", "serializedState", size);
    if (size < serialized_size(s)) {
        LOG_ERR(c, "fmi2SerializeFMUstate: size = %lu bytes, the state needs %lu (fmi2SerializedFMUstateSize)",
                (unsigned long)size, (unsigned long)serialized_size(s));
        return finish(c, RK_ERROR);
    }
    memset(p, 0, SER_HEADER);
    memcpy(p, SER_MAGIC, 8);
    u32 = SER_VERSION;
    memcpy(p + 8, &u32, 4);
    iface_bytes(iface);
    memcpy(p + 16, iface, SER_IFACE_LEN);
    payload = sizeof(ApiData) + s->model_size;
    memcpy(p + SER_HEADER, &s->api, sizeof(ApiData));
    memcpy(p + SER_HEADER + sizeof(ApiData), s->model, (size_t)s->model_size);
    sum = fnv1a64(p + SER_HEADER, (size_t)payload);
    memcpy(p + 16 + SER_IFACE_LEN, &payload, 8);
    memcpy(p + 24 + SER_IFACE_LEN, &sum, 8);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    const unsigned char *p = (const unsigned char *)serializedState;
    uint32_t version;
    uint64_t payload, sum;
    size_t model_size;
    char iface[SER_IFACE_LEN];
    ApiData api;
    Snap *s;
    const char *fn = "fmi2DeSerializeFMUstate";
    BEGIN("fmi2DeSerializeFMUstate", M_FMU_STATE);
    if (!FMUstate) return refuse_null(c, fn, "FMUstate", 1);
    if (!p) return refuse_null(c, fn, "serializedState", size);
    if (size < SER_HEADER) {
        LOG_ERR(c, "%s: %lu bytes, fewer than the %d of the header: not a (whole) state of this FMU", fn,
                (unsigned long)size, SER_HEADER);
        return finish(c, RK_ERROR);
    }
    if (memcmp(p, SER_MAGIC, 8) != 0) {
        LOG_ERR(c, "%s: the bytes do not start with this FMU's state marker", fn);
        return finish(c, RK_ERROR);
    }
    memcpy(&version, p + 8, 4);
    if (version != SER_VERSION) {
        LOG_ERR(c, "%s: state format version %lu, this binary reads %u", fn, (unsigned long)version, SER_VERSION);
        return finish(c, RK_ERROR);
    }
    iface_bytes(iface);
    if (memcmp(iface, p + 16, SER_IFACE_LEN) != 0) {
        LOG_ERR(c, "%s: a state of another build (interface '%.64s', this binary's '%s')", fn,
                (const char *)(p + 16), model_interface);
        return finish(c, RK_ERROR);
    }
    memcpy(&payload, p + 16 + SER_IFACE_LEN, 8);
    memcpy(&sum, p + 24 + SER_IFACE_LEN, 8);
    if (payload != (uint64_t)(size - SER_HEADER)) {
        LOG_ERR(c, "%s: the header announces %lu bytes after it, the buffer holds %lu: truncated or padded", fn,
                (unsigned long)payload, (unsigned long)(size - SER_HEADER));
        return finish(c, RK_ERROR);
    }
    model_size = model_state_size(c->model);
    if (payload != sizeof(ApiData) + model_size) {
        LOG_ERR(c, "%s: %lu bytes of state, this model's state has %lu", fn, (unsigned long)payload,
                (unsigned long)(sizeof(ApiData) + model_size));
        return finish(c, RK_ERROR);
    }
    if (fnv1a64(p + SER_HEADER, (size_t)payload) != sum) {
        LOG_ERR(c, "%s: checksum mismatch: the state's bytes are corrupted", fn);
        return finish(c, RK_ERROR);
    }
    memcpy(&api, p + SER_HEADER, sizeof api);
    if (!valid_fmi_state(api.fmi_state)) {
        LOG_ERR(c, "%s: the state holds an invalid FMI state %ld", fn, (long)api.fmi_state);
        return finish(c, RK_ERROR);
    }
    s = snap_for(c, FMUstate, model_size, fn);
    if (!s) return finish(c, RK_ERROR);
    s->api = api;
    memcpy(s->model, p + SER_HEADER + sizeof(ApiData), model_size);
    return fmi2OK;
}

/* ---- Co-Simulation ---- */

/* Two host times count as the same within this: 1e-9 relative, 1e-9 s absolute below 1 s (a
 * host summing its steps drifts by far less; a real mismatch is a step or more). */
static double time_tolerance(double t) { return 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0); }

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    double t = currentCommunicationPoint, h = communicationStepSize, end, tol;
    char a[32], b[32], d[32], e[32];
    int s;
    (void)noSetFMUStatePriorToCurrentPoint; /* states are plain copies: nothing to release */
    BEGIN("fmi2DoStep", M_DO_STEP);
    /* the messages' numbers are formatted only when a check fails: formatting costs more than a step */
    if (!(isfinite(h) && h > 0.0)) {
        fmt_d(h, a);
        LOG_ERR(c, "fmi2DoStep: communicationStepSize = %s must be finite and > 0", a);
        return finish(c, RK_ERROR);
    }
    tol = time_tolerance(c->time_s);
    if (!isfinite(t) || fabs(t - c->time_s) > tol) {
        fmt_d(t, a);
        fmt_d(c->time_s, b);
        fmt_d(tol, d);
        fmt_d(t - c->time_s, e);
        LOG_ERR(c, "fmi2DoStep: currentCommunicationPoint = %s differs from the FMU's time %s by %s, more than "
                   "the tolerance %s s (1e-9 * max(1, |time|))", a, b, e, d);
        return finish(c, RK_ERROR);
    }
    end = t + h;
    if (c->stop_defined && end > c->stop_time_s + time_tolerance(c->stop_time_s)) {
        fmt_d(end, a);
        fmt_d(c->stop_time_s, b);
        fmt_d(time_tolerance(c->stop_time_s), d);
        LOG_ERR(c, "fmi2DoStep: the step would end at %s, past stopTime = %s (fmi2SetupExperiment) by more than "
                   "the tolerance %s s (1e-9 * max(1, |stopTime|))", a, b, d);
        return finish(c, RK_ERROR);
    }
    s = model_do_step(c->model, t, h);
    if (s <= RK_WARNING) {
        c->time_s = end; /* the host's own t + h: the next call's currentCommunicationPoint */
        return (fmi2Status)s;
    }
    if (s == RK_DISCARD) {
        c->state = S_STEP_FAILED; /* the time stays at t: fmi2LastSuccessfulTime */
        return fmi2Discard;
    }
    return finish(c, s);
}

fmi2Status fmi2CancelStep(fmi2Component comp) {
    Inst *c = (Inst *)comp;
    if (!c) return fmi2Error;
    /* Only allowed in stepInProgress, which never occurs: fmi2DoStep is synchronous. */
    LOG_ERR(c, "fmi2CancelStep: not allowed in state %s (allowed in: stepInProgress, which this FMU never enters: "
               "fmi2DoStep returns when the step is done)", state_name(c->state));
    if (c->state != S_FATAL) c->state = S_ERROR;
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    BEGIN("fmi2SetRealInputDerivatives", M_SET);
    if (nvr == 0) return fmi2OK;
    LOG_ERR(c, "fmi2SetRealInputDerivatives: not supported (canInterpolateInputs = false): inputs are held "
               "constant over a step");
    return finish(c, RK_ERROR);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    BEGIN("fmi2GetRealOutputDerivatives", M_STATUS | S_ERROR);
    if (nvr == 0) return fmi2OK;
    LOG_ERR(c, "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder = 0)");
    return finish(c, RK_ERROR);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    BEGIN("fmi2GetDirectionalDerivative", M_GET);
    LOG_ERR(c, "fmi2GetDirectionalDerivative: not supported (providesDirectionalDerivative = false)");
    return finish(c, RK_ERROR);
}

static const char *status_kind_name(fmi2StatusKind s) {
    switch (s) {
    case fmi2DoStepStatus: return "fmi2DoStepStatus";
    case fmi2PendingStatus: return "fmi2PendingStatus";
    case fmi2LastSuccessfulTime: return "fmi2LastSuccessfulTime";
    case fmi2Terminated: return "fmi2Terminated";
    default: return "unknown";
    }
}

/* A status kind a function does not provide: fmi2Discard (the standard's answer), logged. */
static fmi2Status no_such_status(Inst *c, const char *fn, fmi2StatusKind s) {
    rk_logf(&c->lg, RK_DISCARD, "logStatusWarning", "%s: status kind %s (%d) is not provided: %s", fn,
            status_kind_name(s), (int)s,
            (s == fmi2DoStepStatus || s == fmi2PendingStatus) ? "fmi2DoStep never returns fmi2Pending"
                                                               : "see the FMI 2.0 table of status kinds");
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    BEGIN("fmi2GetStatus", M_STATUS);
    if (!value) return refuse_null(c, "fmi2GetStatus", "value", 1);
    return no_such_status(c, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN("fmi2GetRealStatus", M_STATUS);
    if (!value) return refuse_null(c, "fmi2GetRealStatus", "value", 1);
    if (s != fmi2LastSuccessfulTime) return no_such_status(c, "fmi2GetRealStatus", s);
    *value = c->time_s;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value) {
    BEGIN("fmi2GetIntegerStatus", M_STATUS);
    if (!value) return refuse_null(c, "fmi2GetIntegerStatus", "value", 1);
    return no_such_status(c, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN("fmi2GetBooleanStatus", M_STATUS);
    if (!value) return refuse_null(c, "fmi2GetBooleanStatus", "value", 1);
    if (s != fmi2Terminated) return no_such_status(c, "fmi2GetBooleanStatus", s);
    *value = model_terminated(c->model) ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    BEGIN("fmi2GetStringStatus", M_STATUS);
    if (!value) return refuse_null(c, "fmi2GetStringStatus", "value", 1);
    return no_such_status(c, "fmi2GetStringStatus", s);
}

/* ---- Model Exchange ---- */

/* An ME call on a Co-Simulation instance: refused, saying so (its states would say only "wrong state"). */
#define BEGIN_ME(fn, mask)                                                                            \
    Inst *c = (Inst *)comp;                                                                           \
    if (!c) return fmi2Error;                                                                         \
    if (!c->me) {                                                                                     \
        LOG_ERR(c, "%s: a Model Exchange function; this instance was instantiated as fmi2CoSimulation", fn); \
        if (c->state != S_FATAL) c->state = S_ERROR;                                                  \
        return fmi2Error;                                                                             \
    }                                                                                                 \
    if (!(c->state & (mask))) return refuse_state(c, fn, (mask))

static int check_count(Inst *c, const char *fn, const char *what, size_t n, size_t want) {
    if (n == want) return 1;
    LOG_ERR(c, "%s: %s = %lu, this FMU has %lu", fn, what, (unsigned long)n, (unsigned long)want);
    return 0;
}

fmi2Status fmi2EnterEventMode(fmi2Component comp) {
    BEGIN_ME("fmi2EnterEventMode", M_ENTER_EVENT);
    c->state = S_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info) {
    RkEventInfo ei;
    int s;
    BEGIN_ME("fmi2NewDiscreteStates", M_NEW_DISCRETE);
    if (!info) return refuse_null(c, "fmi2NewDiscreteStates", "fmi2eventInfo", 1);
    s = model_me_event_update(c->model, &ei);
    if (s >= RK_ERROR) return finish(c, s);
    info->newDiscreteStatesNeeded = ei.new_discrete_states_needed ? fmi2True : fmi2False;
    info->terminateSimulation = ei.terminate_simulation ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = ei.nominals_changed ? fmi2True : fmi2False;
    info->valuesOfContinuousStatesChanged = ei.values_changed ? fmi2True : fmi2False;
    info->nextEventTimeDefined = ei.next_event_time_defined ? fmi2True : fmi2False;
    info->nextEventTime = ei.next_event_time_defined ? ei.next_event_time : 0.0;
    return (fmi2Status)s;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) {
    BEGIN_ME("fmi2EnterContinuousTimeMode", M_ENTER_CONT);
    c->state = S_CONT;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    int enter = 0, term = 0, s;
    (void)noSetFMUStatePriorToCurrentPoint; /* states are plain copies: nothing to release */
    BEGIN_ME("fmi2CompletedIntegratorStep", M_COMPLETED);
    if (!enterEventMode) return refuse_null(c, "fmi2CompletedIntegratorStep", "enterEventMode", 1);
    if (!terminateSimulation) return refuse_null(c, "fmi2CompletedIntegratorStep", "terminateSimulation", 1);
    s = model_me_step_completed(c->model, &enter, &term);
    if (s >= RK_ERROR) return finish(c, s);
    *enterEventMode = enter ? fmi2True : fmi2False;
    *terminateSimulation = term ? fmi2True : fmi2False;
    return (fmi2Status)s;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time) {
    char a[32];
    int s;
    BEGIN_ME("fmi2SetTime", M_SET_TIME);
    if (!isfinite(time)) {
        fmt_d(time, a);
        LOG_ERR(c, "fmi2SetTime: time = %s must be finite", a);
        return finish(c, RK_ERROR);
    }
    s = model_me_set_time(c->model, time);
    if (s >= RK_ERROR) return finish(c, s);
    c->time_s = time;
    return (fmi2Status)s;
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t nx) {
    BEGIN_ME("fmi2SetContinuousStates", M_SET_STATES);
    if (!check_count(c, "fmi2SetContinuousStates", "nx", nx, model_n_states(c->model))) return finish(c, RK_ERROR);
    if (nx == 0) return fmi2OK;
    if (!x) return refuse_null(c, "fmi2SetContinuousStates", "x", nx);
    return finish(c, model_me_set_states(c->model, x));
}

/* The getters of arrays: derivatives, event indicators, states, nominals */
#define ME_ARRAY(NAME, MASK, ARG, COUNT_NAME, COUNT_FN, MODEL_FN)                                  \
    fmi2Status NAME(fmi2Component comp, fmi2Real ARG[], size_t n) {                               \
        BEGIN_ME(#NAME, MASK);                                                                    \
        if (!check_count(c, #NAME, COUNT_NAME, n, COUNT_FN(c->model))) return finish(c, RK_ERROR); \
        if (n == 0) return fmi2OK;                                                                \
        if (!ARG) return refuse_null(c, #NAME, #ARG, n);                                          \
        return finish(c, MODEL_FN(c->model, ARG));                                                \
    }

ME_ARRAY(fmi2GetDerivatives, M_GET_ME, derivatives, "nx", model_n_states, model_me_derivatives)
ME_ARRAY(fmi2GetEventIndicators, M_GET_ME, eventIndicators, "ni", model_n_indicators, model_me_indicators)
ME_ARRAY(fmi2GetContinuousStates, M_GET_ME, x, "nx", model_n_states, model_me_get_states)
ME_ARRAY(fmi2GetNominalsOfContinuousStates, M_NOMINALS, x_nominal, "nx", model_n_states, model_me_nominals)
