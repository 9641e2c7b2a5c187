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
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "common.h"
#include "model.h"
#include "resources.h"

/* the arrays go to common.c's loops as unsigned / int */
typedef char rk_vr_is_unsigned[sizeof(fmi2ValueReference) == sizeof(unsigned) ? 1 : -1];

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

typedef struct {
    fmi2CallbackFunctions cb; /* a copy: the host's struct need not outlive the call */
    int host_memory;          /* 1: cb.allocateMemory/freeMemory in use, else calloc/free */
    RkMem mem;                /* the same for FMU states */
    char *name;
    RkLogger lg; /* lg.ctx = this instance; the model keeps &lg */
    void *model;
    unsigned categories, categories_at_instantiation;
    FmiState state;
    int me; /* 1: instantiated as fmi2ModelExchange */
    RkExperiment x;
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

static void *host_alloc(void *ctx, size_t n) { return mem_alloc((const Inst *)ctx, n); }
static void host_free(void *ctx, void *p) { mem_free((const Inst *)ctx, p); }

/* ---- logging ---- */
static void api_log(void *ctx, int status, const char *category, const char *message) {
    Inst *c = (Inst *)ctx;
    if (!c || !c->cb.logger || !rk_log_wanted(c->categories, status, category)) return;
    /* The host's logger is printf-like (its 5th argument is a format string): a message may hold
     * '%' (a folder "50%", a URI's %20), which as a format would read arguments that are not
     * there.  So the message is always the argument of a "%s" format. */
    c->cb.logger(c->cb.componentEnvironment, c->name ? c->name : "?", (fmi2Status)status,
                 category ? category : "logAll", "%s", message);
}

#define LOG_ERR(c, ...) rk_logf(&(c)->lg, RK_ERROR, "logStatusError", __VA_ARGS__)

static const char *state_name(FmiState s) { return rk_state_name((unsigned)s, STATE_NAMES, N_STATES); }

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
    rk_log_refused_state(&c->lg, fn, (unsigned)c->state, mask, STATE_NAMES, N_STATES);
    if (c->state != S_FATAL) c->state = S_ERROR;
    return fmi2Error;
}

static fmi2Status refuse_null(Inst *c, const char *fn, const char *arg, size_t n) {
    return finish(c, rk_null_arg(&c->lg, fn, arg, n));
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
    BEGIN("fmi2SetDebugLogging", M_DEBUG_LOGGING);
    return finish(c, rk_debug_logging(&c->lg, "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories,
                                      categories, &c->categories));
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Inst tmp, *c = NULL;
    char *path = NULL, why[1200];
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
    if (rk_check_resources(&tmp.lg, "fmi2Instantiate", path, "fmuResourceLocation", fmuResourceLocation, "fmuGUID",
                           fmuGUID) != RK_OK)
        goto fail;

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
    c->mem.alloc = host_alloc;
    c->mem.free = host_free;
    c->mem.ctx = c;
    c->lg.log = api_log;
    c->lg.ctx = c;
    c->categories = c->categories_at_instantiation = loggingOn ? RK_CAT_EVERY : 0u;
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
    BEGIN("fmi2SetupExperiment", M_SETUP);
    if (rk_experiment_setup(&c->x, &c->lg, "fmi2SetupExperiment", toleranceDefined, tolerance, startTime,
                            stopTimeDefined, stopTime) != RK_OK)
        return finish(c, RK_ERROR);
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
        c->x.initialized = 1;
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
    memset(&c->x, 0, sizeof c->x);
    c->categories = c->categories_at_instantiation;
    return (fmi2Status)s;
}

/* ---- getters and setters: common.c's loops ---- */
#define GETTER(NAME, CTYPE, KIND)                                                                     \
    fmi2Status NAME(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, CTYPE value[]) {  \
        BEGIN(#NAME, M_GET);                                                                          \
        if (nvr > 0 && !vr) return refuse_null(c, #NAME, "vr", nvr);                                  \
        if (nvr > 0 && !value) return refuse_null(c, #NAME, "value", nvr);                            \
        return finish(c, rk_get_values(c->model, vr, nvr, (void *)value, KIND, NULL));                \
    }

GETTER(fmi2GetReal, fmi2Real, RK_V_DOUBLE)
GETTER(fmi2GetInteger, fmi2Integer, RK_V_INT)
GETTER(fmi2GetBoolean, fmi2Boolean, RK_V_BOOL) /* fmi2Boolean is int */
GETTER(fmi2GetString, fmi2String, RK_V_STRING)

#define SETTER(NAME, CTYPE, KIND)                                                                          \
    fmi2Status NAME(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const CTYPE value[]) { \
        BEGIN(#NAME, M_SET);                                                                               \
        if (nvr > 0 && !vr) return refuse_null(c, #NAME, "vr", nvr);                                       \
        if (nvr > 0 && !value) return refuse_null(c, #NAME, "value", nvr);                                 \
        return finish(c, rk_set_values(&c->lg, #NAME, c->model, vr, nvr, (const void *)value, KIND,        \
                                       c->x.initialized, NULL));                                           \
    }

SETTER(fmi2SetReal, fmi2Real, RK_V_DOUBLE)
SETTER(fmi2SetInteger, fmi2Integer, RK_V_INT)
SETTER(fmi2SetBoolean, fmi2Boolean, RK_V_BOOL)
SETTER(fmi2SetString, fmi2String, RK_V_STRING)

/* ---- FMU states: an RkSnap of ApiData and the model's bytes, serialized behind common.c's
 * header (version 2: ApiData holds an RkExperiment). ---- */
#define SER_MAGIC "RKFMI2S" /* + NUL: 8 bytes */
#define SER_VERSION 2u

typedef struct {
    int32_t fmi_state, pad_;
    RkExperiment x;
} ApiData; /* 56 bytes, no padding */

static int valid_fmi_state(int32_t s) {
    return s == S_INSTANTIATED || s == S_INIT || s == S_STEP_COMPLETE || s == S_STEP_FAILED || s == S_TERMINATED
           || s == S_ERROR || s == S_EVENT || s == S_CONT;
}

/* A state of the other interface type (saved by a CS instance into an ME one, or back) */
static int other_type_state(const Inst *c, int32_t s) {
    return c->me ? (s == S_STEP_COMPLETE || s == S_STEP_FAILED) : (s == S_EVENT || s == S_CONT);
}

static int check_snap(Inst *c, const RkSnap *s, const char *fn) {
    return rk_snap_check(&c->lg, fn, "FMUstate", s, sizeof(ApiData), model_state_size(c->model)) == RK_OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    RkSnap *s;
    ApiData api;
    int st;
    BEGIN("fmi2GetFMUstate", M_FMU_STATE);
    if (!FMUstate) return refuse_null(c, "fmi2GetFMUstate", "FMUstate", 1);
    s = rk_snap_for(&c->lg, &c->mem, "fmi2GetFMUstate", "FMUstate", FMUstate, sizeof(ApiData),
                    model_state_size(c->model));
    if (!s) return finish(c, RK_ERROR);
    st = model_get_state(c->model, s->bytes + sizeof(ApiData));
    if (st >= RK_ERROR) return finish(c, st);
    memset(&api, 0, sizeof api);
    api.fmi_state = (int32_t)c->state;
    api.x = c->x;
    memcpy(s->bytes, &api, sizeof api);
    return (fmi2Status)st;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    const RkSnap *s = (const RkSnap *)FMUstate;
    ApiData api;
    int st;
    BEGIN("fmi2SetFMUstate", M_FMU_STATE);
    if (!check_snap(c, s, "fmi2SetFMUstate")) return finish(c, RK_ERROR);
    memcpy(&api, s->bytes, sizeof api);
    if (other_type_state(c, api.fmi_state)) {
        LOG_ERR(c, "fmi2SetFMUstate: the state was saved in state %s of a %s instance; this instance is %s",
                state_name((FmiState)api.fmi_state), c->me ? "Co-Simulation" : "Model Exchange",
                c->me ? "Model Exchange" : "Co-Simulation");
        return finish(c, RK_ERROR);
    }
    st = model_set_state(c->model, s->bytes + sizeof(ApiData));
    if (st >= RK_ERROR) return finish(c, st);
    c->state = (FmiState)api.fmi_state;
    c->x = api.x;
    return (fmi2Status)st;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2FreeFMUstate", M_FMU_STATE);
    return finish(c, rk_snap_free(&c->lg, &c->mem, "fmi2FreeFMUstate", "FMUstate", FMUstate));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN("fmi2SerializedFMUstateSize", M_FMU_STATE);
    if (!size) return refuse_null(c, "fmi2SerializedFMUstateSize", "size", 1);
    if (!check_snap(c, (const RkSnap *)FMUstate, "fmi2SerializedFMUstateSize")) return finish(c, RK_ERROR);
    *size = rk_snap_serialized_size((const RkSnap *)FMUstate);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    const RkSnap *s = (const RkSnap *)FMUstate;
    BEGIN("fmi2SerializeFMUstate", M_FMU_STATE);
    if (!check_snap(c, s, "fmi2SerializeFMUstate")) return finish(c, RK_ERROR);
    if (!serializedState) return refuse_null(c, "fmi2SerializeFMUstate", "serializedState", size);
    return finish(c, rk_snap_serialize(&c->lg, "fmi2SerializeFMUstate", "fmi2SerializedFMUstateSize", s,
                                       (unsigned char *)serializedState, size, SER_MAGIC, SER_VERSION));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    const unsigned char *payload;
    size_t model_size;
    ApiData api;
    RkSnap *s;
    const char *fn = "fmi2DeSerializeFMUstate";
    BEGIN("fmi2DeSerializeFMUstate", M_FMU_STATE);
    if (!FMUstate) return refuse_null(c, fn, "FMUstate", 1);
    if (!serializedState) return refuse_null(c, fn, "serializedState", size);
    model_size = model_state_size(c->model);
    payload = rk_ser_payload(&c->lg, fn, (const unsigned char *)serializedState, size, SER_MAGIC, SER_VERSION,
                             sizeof(ApiData), model_size);
    if (!payload) return finish(c, RK_ERROR);
    memcpy(&api, payload, sizeof api);
    if (!valid_fmi_state(api.fmi_state)) {
        LOG_ERR(c, "%s: the state holds an invalid FMI state %ld", fn, (long)api.fmi_state);
        return finish(c, RK_ERROR);
    }
    s = rk_snap_for(&c->lg, &c->mem, fn, "FMUstate", FMUstate, sizeof(ApiData), model_size);
    if (!s) return finish(c, RK_ERROR);
    memcpy(s->bytes, payload, sizeof(ApiData) + model_size);
    return fmi2OK;
}

/* ---- Co-Simulation ---- */
fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    double t = currentCommunicationPoint, h = communicationStepSize;
    int s;
    (void)noSetFMUStatePriorToCurrentPoint; /* states are plain copies: nothing to release */
    BEGIN("fmi2DoStep", M_DO_STEP);
    if (rk_check_step(&c->x, &c->lg, "fmi2DoStep", "fmi2SetupExperiment", t, h) != RK_OK) return finish(c, RK_ERROR);
    s = model_do_step(c->model, t, h);
    if (s <= RK_WARNING) {
        c->x.time_s = t + h; /* the host's own t + h: the next call's currentCommunicationPoint */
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
    *value = c->x.time_s;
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
    c->x.time_s = time;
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
