/*
 * The FMI 3.0 Co-Simulation and Model Exchange API over model.h (the same model callbacks as
 * fmi2Functions.c): state machines, argument checks, logging, FMU states.  No physics.
 *
 * States (FMI 3.0, sections 3.2 and 4.2): instantiated -> initializationMode -> (CS) stepMode, or
 * eventMode when the host instantiated with eventModeUsed, <-> eventMode (fmi3EnterEventMode /
 * fmi3EnterStepMode); (ME) eventMode <-> continuousTimeMode; -> terminated; error after fmi3Error,
 * fatal after fmi3Fatal (as fmi2Functions.c).  Configuration modes and clocks do not occur.
 *
 * Co-Simulation events.  With earlyReturnAllowed, fmi3DoStep ends at the first sign change of
 * the model's event indicators (model_me_indicators: for the rocket the liftoff, rail exit, hold
 * end, apogee, landing), located by bisection to 1e-12 s relative by re-stepping from the saved
 * start (the model's own step then ends just after the event), and returns earlyReturn with
 * lastSuccessfulTime there; with eventModeUsed it also sets eventHandlingNeeded.  (Only for a model
 * with continuous states: without, an indicator changes at a step's start, where the model samples.)  A model without
 * continuous states (the Recovery logic) announces its time events (a parachute due at apogee +
 * delay) as fmi3UpdateDiscreteStates' nextEventTime, asked of model_cs_next_event_time; its steps
 * return early at that time.  A model with states runs its own time events
 * inside the step (its kernel does) and announces none.
 *
 * Event indicators are also Float64 variables (modelDescription's EventIndicator elements):
 * value references RK_INDICATOR_VR0 .. + n - 1 (a define of the build: the variable table's size);
 * RK_INDICATOR_VR0 + n is the independent variable time.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "common.h"
#include "model.h"
#include "resources.h"

#ifndef RK_INDICATOR_VR0
#error "RK_INDICATOR_VR0 (the first event indicator's value reference) must be defined by the build"
#endif

typedef enum {
    S_INSTANTIATED = 1 << 0,
    S_INIT = 1 << 1,
    S_STEP = 1 << 2,
    S_EVENT = 1 << 3,
    S_CONT = 1 << 4,
    S_TERMINATED = 1 << 5,
    S_ERROR = 1 << 6,
    S_FATAL = 1 << 7
} FmiState;

static const char *const STATE_NAMES[] = {"instantiated", "initializationMode", "stepMode", "eventMode",
                                          "continuousTimeMode", "terminated", "error", "fatal"};
#define N_STATES 8

#define M_ANY_BUT_FATAL (S_INSTANTIATED | S_INIT | S_STEP | S_EVENT | S_CONT | S_TERMINATED | S_ERROR)
#define M_GET (S_INIT | S_STEP | S_EVENT | S_CONT | S_TERMINATED | S_ERROR)
#define M_SET (S_INSTANTIATED | S_INIT | S_STEP | S_EVENT | S_CONT)
#define M_TERMINATE (S_STEP | S_EVENT | S_CONT | S_ERROR)

/* the arrays go to common.c's loops as unsigned / int / bool */
typedef char rk_vr_is_unsigned[sizeof(fmi3ValueReference) == sizeof(unsigned) ? 1 : -1];
typedef char rk_int32_is_int[sizeof(fmi3Int32) == sizeof(int) && (fmi3Int32)-1 < 0 ? 1 : -1];

typedef struct {
    fmi3LogMessageCallback log_cb;
    fmi3InstanceEnvironment env;
    char *name;
    RkLogger lg;
    void *model;
    unsigned categories, categories_at_instantiation;
    FmiState state;
    int me, event_mode_used, early_return_allowed;
    RkExperiment x;
    size_t nz, nx, state_size;
    double *z0, *z1;          /* indicator work arrays (nz) */
    int have_z;               /* fmi3GetFloat64: z1 holds this call's indicators */
    unsigned char *work;      /* the model state at a step's start (state_size) */
    int next_defined;         /* CS: the model's next time event (model_cs_next_event_time) */
    double next_time_s;
} Inst;

static void api_log(void *ctx, int status, const char *category, const char *message) {
    Inst *c = (Inst *)ctx;
    if (!c || !c->log_cb || !rk_log_wanted(c->categories, status, category)) return;
    c->log_cb(c->env, (fmi3Status)status, category ? category : "logAll", message);
}

#define LOG_ERR(c, ...) rk_logf(&(c)->lg, RK_ERROR, "logStatusError", __VA_ARGS__)

static fmi3Status finish(Inst *c, int status) {
    if (status >= RK_FATAL) {
        c->state = S_FATAL;
        return fmi3Fatal;
    }
    if (status == RK_ERROR) {
        c->state = S_ERROR;
        return fmi3Error;
    }
    return (fmi3Status)status;
}

static fmi3Status refuse_state(Inst *c, const char *fn, unsigned mask) {
    rk_log_refused_state(&c->lg, fn, (unsigned)c->state, mask, STATE_NAMES, N_STATES);
    if (c->state != S_FATAL) c->state = S_ERROR;
    return fmi3Error;
}

static fmi3Status refuse_null(Inst *c, const char *fn, const char *arg, size_t n) {
    return finish(c, rk_null_arg(&c->lg, fn, arg, n));
}

#define BEGIN(fn, mask)                      \
    Inst *c = (Inst *)instance;              \
    if (!c) return fmi3Error;                \
    if (!(c->state & (mask))) return refuse_state(c, fn, (mask))

/* A function of one interface type called on an instance of the other */
#define BEGIN_TYPE(fn, mask, want_me)                                                                        \
    BEGIN(fn, M_ANY_BUT_FATAL | S_FATAL);                                                                    \
    if (c->me != (want_me)) {                                                                                \
        LOG_ERR(c, "%s: a %s function; this instance was instantiated for %s", fn,                          \
                (want_me) ? "Model Exchange" : "Co-Simulation", c->me ? "Model Exchange" : "Co-Simulation"); \
        if (c->state != S_FATAL) c->state = S_ERROR;                                                         \
        return fmi3Error;                                                                                    \
    }                                                                                                        \
    if (!(c->state & (mask))) return refuse_state(c, fn, (mask))

static void fmt_d(double x, char *buf) { rk_format_double(x, buf, 32); }

/* ---- common functions ---- */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    BEGIN("fmi3SetDebugLogging", M_ANY_BUT_FATAL);
    return finish(c, rk_debug_logging(&c->lg, "fmi3SetDebugLogging", loggingOn ? 1 : 0, nCategories, categories,
                                      &c->categories));
}

static void free_inst(Inst *c) {
    if (!c) return;
    if (c->model) model_free(c->model);
    free(c->z0);
    free(c->z1);
    free(c->work);
    free(c->name);
    free(c);
}

static Inst *instantiate(const char *fn, fmi3String instanceName, fmi3String token, fmi3String resourcePath,
                         fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage,
                         int me) {
    Inst tmp, *c;
    char *path;
    size_t n;
    memset(&tmp, 0, sizeof tmp);
    tmp.log_cb = logMessage;
    tmp.env = env;
    tmp.lg.log = api_log;
    tmp.lg.ctx = &tmp;
    tmp.state = S_INSTANTIATED;
    if (!instanceName || !*instanceName) {
        LOG_ERR(&tmp, "%s: instanceName is %s; FMI 3.0 requires a non-empty name", fn, instanceName ? "empty" : "NULL");
        return NULL;
    }
    if (!token) {
        LOG_ERR(&tmp, "%s: instantiationToken is NULL; it must be modelDescription.xml's instantiationToken", fn);
        return NULL;
    }
    path = rk_resource_path(&tmp.lg, fn, resourcePath);
    if (!path) return NULL;
    if (rk_check_resources(&tmp.lg, fn, path, "resourcePath", resourcePath, "instantiationToken", token) != RK_OK) {
        free(path);
        return NULL;
    }
    c = (Inst *)calloc(1, sizeof(Inst));
    n = strlen(instanceName);
    if (!c || !(c->name = (char *)malloc(n + 1))) {
        LOG_ERR(&tmp, "%s: out of memory", fn);
        free(c);
        free(path);
        return NULL;
    }
    memcpy(c->name, instanceName, n + 1);
    c->log_cb = logMessage;
    c->env = env;
    c->lg.log = api_log;
    c->lg.ctx = c;
    c->categories = c->categories_at_instantiation = loggingOn ? RK_CAT_EVERY : 0u;
    c->state = S_INSTANTIATED;
    c->me = me;
    c->model = model_new(path, &c->lg);
    if (!c->model) {
        LOG_ERR(c, "%s: the model could not be made from '%s'", fn, path);
        free(path);
        free_inst(c);
        return NULL;
    }
    free(path);
    c->nz = model_n_indicators(c->model);
    c->nx = model_n_states(c->model);
    c->state_size = model_state_size(c->model);
    c->z0 = (double *)calloc(c->nz + 1, sizeof(double));
    c->z1 = (double *)calloc(c->nz + 1, sizeof(double));
    c->work = (unsigned char *)malloc(c->state_size + 1);
    if (!c->z0 || !c->z1 || !c->work) {
        LOG_ERR(c, "%s: out of memory", fn);
        free_inst(c);
        return NULL;
    }
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)visible;
    return instantiate("fmi3InstantiateModelExchange", instanceName, instantiationToken, resourcePath, loggingOn,
                       instanceEnvironment, logMessage, 1);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Inst *c;
    (void)visible; (void)requiredIntermediateVariables; (void)intermediateUpdate;
    c = instantiate("fmi3InstantiateCoSimulation", instanceName, instantiationToken, resourcePath, loggingOn,
                    instanceEnvironment, logMessage, 0);
    if (!c) return NULL;
    if (nRequiredIntermediateVariables > 0) {
        LOG_ERR(c, "fmi3InstantiateCoSimulation: nRequiredIntermediateVariables = %lu: this FMU provides no "
                   "intermediate updates (providesIntermediateUpdate = false); pass 0",
                (unsigned long)nRequiredIntermediateVariables);
        free_inst(c);
        return NULL;
    }
    c->event_mode_used = eventModeUsed ? 1 : 0;
    c->early_return_allowed = earlyReturnAllowed ? 1 : 0;
    return c;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU has no <ScheduledExecution>: instantiate it for "
                   "Co-Simulation or Model Exchange");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free_inst((Inst *)instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    BEGIN("fmi3EnterInitializationMode", S_INSTANTIATED);
    if (rk_experiment_setup(&c->x, &c->lg, "fmi3EnterInitializationMode", toleranceDefined, tolerance, startTime,
                            stopTimeDefined, stopTime) != RK_OK)
        return finish(c, RK_ERROR);
    if (finish(c, model_setup(c->model, startTime)) >= fmi3Error) return fmi3Error;
    c->state = S_INIT;
    return fmi3OK;
}

/* A Co-Simulation instance's next time event (model_cs_next_event_time, later than now): 1 and
 * *t_next (host time, s), or 0. */
static int query_next_event(Inst *c, double *t_next) {
    double t;
    if (c->me || !c->x.initialized) return 0;
    t = model_cs_next_event_time(c->model);
    if (!(t > c->x.time_s) || !isfinite(t)) return 0; /* NaN: none */
    *t_next = t;
    return 1;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    int s;
    BEGIN("fmi3ExitInitializationMode", S_INIT);
    s = model_exit_init(c->model);
    if (s <= RK_WARNING && c->me) {
        int s2 = model_me_begin(c->model);
        if (s2 > s) s = s2;
    }
    if (s == RK_DISCARD) s = RK_ERROR; /* no retry exists for initialization */
    if (s >= RK_ERROR) return finish(c, s);
    c->x.initialized = 1;
    c->state = (c->me || c->event_mode_used) ? S_EVENT : S_STEP;
    c->next_defined = query_next_event(c, &c->next_time_s);
    return (fmi3Status)s;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    BEGIN("fmi3EnterEventMode", S_STEP | S_CONT | S_EVENT);
    if (!c->me && !c->event_mode_used) {
        LOG_ERR(c, "fmi3EnterEventMode: this Co-Simulation instance was instantiated with eventModeUsed = false");
        return finish(c, RK_ERROR);
    }
    c->state = S_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    BEGIN("fmi3Terminate", M_TERMINATE);
    c->state = S_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    int s;
    BEGIN("fmi3Reset", M_ANY_BUT_FATAL);
    s = model_reset(c->model);
    if (s >= RK_ERROR) return finish(c, s);
    c->state = S_INSTANTIATED;
    memset(&c->x, 0, sizeof c->x);
    c->next_defined = 0;
    c->categories = c->categories_at_instantiation;
    return (fmi3Status)s;
}

/* ---- getters and setters ----
 * Every variable is a scalar: nValues must equal nValueReferences.  Float64 value references from
 * RK_INDICATOR_VR0 on are the event indicators (read-only). */
static int check_n(Inst *c, const char *fn, size_t nvr, size_t nvalues) {
    if (nvr == nvalues) return 1;
    LOG_ERR(c, "%s: nValues = %lu differs from nValueReferences = %lu: every variable of this FMU is a scalar", fn,
            (unsigned long)nvalues, (unsigned long)nvr);
    return 0;
}

#define ARGS_CHECK(fn)                                                                   \
    if (!check_n(c, fn, nValueReferences, nValues)) return finish(c, RK_ERROR);          \
    if (nValueReferences > 0 && !valueReferences) return refuse_null(c, fn, "valueReferences", nValueReferences); \
    if (nValueReferences > 0 && !values) return refuse_null(c, fn, "values", nValueReferences)

static int is_indicator(unsigned vr) { return vr >= RK_INDICATOR_VR0; }

/* A Float64 by value reference: the event indicators and time after the model's variables */
static int get_float64(void *ctx, unsigned vr, double *value) {
    Inst *c = (Inst *)ctx;
    if (is_indicator(vr) && vr - RK_INDICATOR_VR0 < c->nz) {
        if (!c->have_z) {
            int s;
            if (!c->x.initialized) {
                LOG_ERR(c, "fmi3GetFloat64: the event indicators (valueReference %u) are known after "
                           "fmi3ExitInitializationMode", vr);
                return RK_ERROR;
            }
            s = model_me_indicators(c->model, c->z1);
            if (s >= RK_ERROR) return s;
            c->have_z = 1;
        }
        *value = c->z1[vr - RK_INDICATOR_VR0];
        return RK_OK;
    }
    if (is_indicator(vr) && vr - RK_INDICATOR_VR0 == c->nz) {
        *value = c->x.time_s;
        return RK_OK;
    }
    return model_get_real(c->model, vr, value);
}

static int set_float64(void *ctx, unsigned vr, double value, int initialized) {
    Inst *c = (Inst *)ctx;
    if (is_indicator(vr) && vr - RK_INDICATOR_VR0 <= c->nz) {
        LOG_ERR(c, "fmi3SetFloat64: valueReference %u is an event indicator or time: it cannot be set", vr);
        return RK_ERROR;
    }
    return model_set_real(c->model, vr, value, initialized);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    BEGIN("fmi3GetFloat64", M_GET);
    ARGS_CHECK("fmi3GetFloat64");
    c->have_z = 0;
    return finish(c, rk_get_values(c, valueReferences, nValueReferences, values, RK_V_DOUBLE, get_float64));
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    int s;
    BEGIN("fmi3SetFloat64", M_SET);
    ARGS_CHECK("fmi3SetFloat64");
    s = rk_set_values(&c->lg, "fmi3SetFloat64", c, valueReferences, nValueReferences, values, RK_V_DOUBLE,
                      c->x.initialized, set_float64);
    if (s < RK_ERROR && c->x.initialized) c->next_defined = query_next_event(c, &c->next_time_s);
    return finish(c, s);
}

#define GETTER(NAME, CTYPE, KIND)                                                                           \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                    CTYPE values[], size_t nValues) {                                                       \
        BEGIN(#NAME, M_GET);                                                                                \
        ARGS_CHECK(#NAME);                                                                                  \
        return finish(c, rk_get_values(c->model, valueReferences, nValueReferences, (void *)values, KIND, NULL)); \
    }
#define SETTER(NAME, CTYPE, KIND)                                                                           \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                    const CTYPE values[], size_t nValues) {                                                 \
        BEGIN(#NAME, M_SET);                                                                                \
        ARGS_CHECK(#NAME);                                                                                  \
        return finish(c, rk_set_values(&c->lg, #NAME, c->model, valueReferences, nValueReferences,           \
                                       (const void *)values, KIND, c->x.initialized, NULL));                \
    }

GETTER(fmi3GetInt32, fmi3Int32, RK_V_INT)
GETTER(fmi3GetBoolean, fmi3Boolean, RK_V_BOOL8)
GETTER(fmi3GetString, fmi3String, RK_V_STRING)
SETTER(fmi3SetInt32, fmi3Int32, RK_V_INT)
SETTER(fmi3SetBoolean, fmi3Boolean, RK_V_BOOL8)
SETTER(fmi3SetString, fmi3String, RK_V_STRING)

/* The types this FMU has no variable of: any value reference is refused. */
#define NO_SUCH_TYPE(NAME, CTYPE, CONST)                                                                     \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                    CONST CTYPE values[], size_t nValues) {                                                  \
        BEGIN(#NAME, M_GET | M_SET);                                                                         \
        (void)values; (void)nValues;                                                                         \
        if (nValueReferences == 0) return fmi3OK;                                                            \
        LOG_ERR(c, "%s: valueReference %u: this FMU has no variable of this type (only Float64, Int32, Boolean, " \
                   "String)", #NAME, valueReferences ? valueReferences[0] : 0u);                             \
        return finish(c, RK_ERROR);                                                                          \
    }
#define EMPTY
NO_SUCH_TYPE(fmi3GetFloat32, fmi3Float32, EMPTY)
NO_SUCH_TYPE(fmi3GetInt8, fmi3Int8, EMPTY)
NO_SUCH_TYPE(fmi3GetUInt8, fmi3UInt8, EMPTY)
NO_SUCH_TYPE(fmi3GetInt16, fmi3Int16, EMPTY)
NO_SUCH_TYPE(fmi3GetUInt16, fmi3UInt16, EMPTY)
NO_SUCH_TYPE(fmi3GetUInt32, fmi3UInt32, EMPTY)
NO_SUCH_TYPE(fmi3GetInt64, fmi3Int64, EMPTY)
NO_SUCH_TYPE(fmi3GetUInt64, fmi3UInt64, EMPTY)
NO_SUCH_TYPE(fmi3SetFloat32, fmi3Float32, const)
NO_SUCH_TYPE(fmi3SetInt8, fmi3Int8, const)
NO_SUCH_TYPE(fmi3SetUInt8, fmi3UInt8, const)
NO_SUCH_TYPE(fmi3SetInt16, fmi3Int16, const)
NO_SUCH_TYPE(fmi3SetUInt16, fmi3UInt16, const)
NO_SUCH_TYPE(fmi3SetUInt32, fmi3UInt32, const)
NO_SUCH_TYPE(fmi3SetInt64, fmi3Int64, const)
NO_SUCH_TYPE(fmi3SetUInt64, fmi3UInt64, const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    return fmi3GetUInt8(instance, valueReferences, nValueReferences, (fmi3UInt8 *)(void *)values, nValues);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes;
    return fmi3SetUInt8(instance, valueReferences, nValueReferences, (const fmi3UInt8 *)(const void *)values, nValues);
}

/* ---- what this FMU does not provide (the model description says so) ---- */
#define UNSUPPORTED(fn, why)                    \
    do {                                        \
        LOG_ERR(c, "%s: not supported: %s", fn, why); \
        return finish(c, RK_ERROR);             \
    } while (0)

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    (void)valueReferences; (void)values;
    BEGIN("fmi3GetClock", M_ANY_BUT_FATAL);
    if (nValueReferences == 0) return fmi3OK;
    UNSUPPORTED("fmi3GetClock", "this FMU has no clocks");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    (void)valueReferences; (void)values;
    BEGIN("fmi3SetClock", M_ANY_BUT_FATAL);
    if (nValueReferences == 0) return fmi3OK;
    UNSUPPORTED("fmi3SetClock", "this FMU has no clocks");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference; (void)nDependencies;
    BEGIN("fmi3GetNumberOfVariableDependencies", M_ANY_BUT_FATAL);
    UNSUPPORTED("fmi3GetNumberOfVariableDependencies", "the dependencies are in modelDescription.xml's ModelStructure");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    BEGIN("fmi3GetVariableDependencies", M_ANY_BUT_FATAL);
    UNSUPPORTED("fmi3GetVariableDependencies", "the dependencies are in modelDescription.xml's ModelStructure");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    BEGIN("fmi3GetDirectionalDerivative", M_ANY_BUT_FATAL);
    UNSUPPORTED("fmi3GetDirectionalDerivative", "providesDirectionalDerivatives = false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    BEGIN("fmi3GetAdjointDerivative", M_ANY_BUT_FATAL);
    UNSUPPORTED("fmi3GetAdjointDerivative", "providesAdjointDerivatives = false");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    BEGIN("fmi3EnterConfigurationMode", M_ANY_BUT_FATAL);
    UNSUPPORTED("fmi3EnterConfigurationMode", "this FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    BEGIN("fmi3ExitConfigurationMode", M_ANY_BUT_FATAL);
    UNSUPPORTED("fmi3ExitConfigurationMode", "this FMU has no structural parameters");
}

/* the clock functions' arguments are not looked at: they are refused whatever they hold */
#if defined(__GNUC__) || defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif
#define NO_CLOCKS(NAME, ...)                                \
    fmi3Status NAME(fmi3Instance instance, __VA_ARGS__) {   \
        BEGIN(#NAME, M_ANY_BUT_FATAL);                      \
        UNSUPPORTED(#NAME, "this FMU has no clocks");       \
    }
NO_CLOCKS(fmi3GetIntervalDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 a[], fmi3IntervalQualifier q[])
NO_CLOCKS(fmi3GetIntervalFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[], fmi3UInt64 b[],
          fmi3IntervalQualifier q[])
NO_CLOCKS(fmi3GetShiftDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 a[])
NO_CLOCKS(fmi3GetShiftFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[], fmi3UInt64 b[])
NO_CLOCKS(fmi3SetIntervalDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 a[])
NO_CLOCKS(fmi3SetIntervalFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[], const fmi3UInt64 b[])
NO_CLOCKS(fmi3SetShiftDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 a[])
NO_CLOCKS(fmi3SetShiftFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[], const fmi3UInt64 b[])
NO_CLOCKS(fmi3ActivateModelPartition, fmi3ValueReference clockReference, fmi3Float64 activationTime)
#if defined(__GNUC__) || defined(__clang__)
#pragma GCC diagnostic pop
#endif

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    BEGIN("fmi3EvaluateDiscreteStates", M_ANY_BUT_FATAL);
    UNSUPPORTED("fmi3EvaluateDiscreteStates", "this FMU has no clocks");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences; (void)orders; (void)values; (void)nValues;
    BEGIN("fmi3GetOutputDerivatives", M_GET);
    if (nValueReferences == 0) return fmi3OK;
    UNSUPPORTED("fmi3GetOutputDerivatives", "maxOutputDerivativeOrder = 0");
}

/* ---- FMU states: an RkSnap of ApiData and the model's bytes, serialized behind common.c's
 * header (version 2: ApiData holds an RkExperiment) ---- */
#define SER_MAGIC "RKFMI3S"
#define SER_VERSION 2u

typedef struct {
    int32_t fmi_state, me, next_defined, pad_;
    RkExperiment x;
    double next_time_s;
} ApiData; /* 72 bytes, no padding */

static int valid_fmi_state(int32_t s) {
    return s == S_INSTANTIATED || s == S_INIT || s == S_STEP || s == S_EVENT || s == S_CONT || s == S_TERMINATED
           || s == S_ERROR;
}

static int check_snap(Inst *c, const RkSnap *s, const char *fn) {
    return rk_snap_check(&c->lg, fn, "FMUState", s, sizeof(ApiData), c->state_size) == RK_OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    RkSnap *s;
    ApiData api;
    int st;
    BEGIN("fmi3GetFMUState", M_ANY_BUT_FATAL);
    if (!FMUState) return refuse_null(c, "fmi3GetFMUState", "FMUState", 1);
    s = rk_snap_for(&c->lg, NULL, "fmi3GetFMUState", "FMUState", FMUState, sizeof(ApiData), c->state_size);
    if (!s) return finish(c, RK_ERROR);
    st = model_get_state(c->model, s->bytes + sizeof(ApiData));
    if (st >= RK_ERROR) return finish(c, st);
    memset(&api, 0, sizeof api);
    api.fmi_state = (int32_t)c->state;
    api.me = c->me;
    api.next_defined = c->next_defined;
    api.x = c->x;
    api.next_time_s = c->next_time_s;
    memcpy(s->bytes, &api, sizeof api);
    return (fmi3Status)st;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    const RkSnap *s = (const RkSnap *)FMUState;
    ApiData api;
    int st;
    BEGIN("fmi3SetFMUState", M_ANY_BUT_FATAL);
    if (!check_snap(c, s, "fmi3SetFMUState")) return finish(c, RK_ERROR);
    memcpy(&api, s->bytes, sizeof api);
    if (api.me != c->me) {
        LOG_ERR(c, "fmi3SetFMUState: the state was saved by a %s instance; this instance is %s",
                api.me ? "Model Exchange" : "Co-Simulation", c->me ? "Model Exchange" : "Co-Simulation");
        return finish(c, RK_ERROR);
    }
    st = model_set_state(c->model, s->bytes + sizeof(ApiData));
    if (st >= RK_ERROR) return finish(c, st);
    c->state = (FmiState)api.fmi_state;
    c->next_defined = api.next_defined;
    c->x = api.x;
    c->next_time_s = api.next_time_s;
    return (fmi3Status)st;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    BEGIN("fmi3FreeFMUState", M_ANY_BUT_FATAL);
    return finish(c, rk_snap_free(&c->lg, NULL, "fmi3FreeFMUState", "FMUState", FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    BEGIN("fmi3SerializedFMUStateSize", M_ANY_BUT_FATAL);
    if (!size) return refuse_null(c, "fmi3SerializedFMUStateSize", "size", 1);
    if (!check_snap(c, (const RkSnap *)FMUState, "fmi3SerializedFMUStateSize")) return finish(c, RK_ERROR);
    *size = rk_snap_serialized_size((const RkSnap *)FMUState);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    const RkSnap *s = (const RkSnap *)FMUState;
    BEGIN("fmi3SerializeFMUState", M_ANY_BUT_FATAL);
    if (!check_snap(c, s, "fmi3SerializeFMUState")) return finish(c, RK_ERROR);
    if (!serializedState) return refuse_null(c, "fmi3SerializeFMUState", "serializedState", size);
    return finish(c, rk_snap_serialize(&c->lg, "fmi3SerializeFMUState", "fmi3SerializedFMUStateSize", s,
                                       (unsigned char *)serializedState, size, SER_MAGIC, SER_VERSION));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    const unsigned char *payload;
    const char *fn = "fmi3DeserializeFMUState";
    ApiData api;
    RkSnap *s;
    BEGIN("fmi3DeserializeFMUState", M_ANY_BUT_FATAL);
    if (!FMUState) return refuse_null(c, fn, "FMUState", 1);
    if (!serializedState) return refuse_null(c, fn, "serializedState", size);
    payload = rk_ser_payload(&c->lg, fn, (const unsigned char *)serializedState, size, SER_MAGIC, SER_VERSION,
                             sizeof(ApiData), c->state_size);
    if (!payload) return finish(c, RK_ERROR);
    memcpy(&api, payload, sizeof api);
    if (!valid_fmi_state(api.fmi_state)) {
        LOG_ERR(c, "%s: the state holds an invalid FMI state %ld", fn, (long)api.fmi_state);
        return finish(c, RK_ERROR);
    }
    s = rk_snap_for(&c->lg, NULL, fn, "FMUState", FMUState, sizeof(ApiData), c->state_size);
    if (!s) return finish(c, RK_ERROR);
    memcpy(s->bytes, payload, sizeof(ApiData) + c->state_size);
    return fmi3OK;
}

/* ---- event mode (Model Exchange, and Co-Simulation with eventModeUsed) ---- */
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    RkEventInfo ei;
    int s = RK_OK;
    BEGIN("fmi3UpdateDiscreteStates", S_EVENT);
    memset(&ei, 0, sizeof ei);
    if (c->me) {
        s = model_me_event_update(c->model, &ei);
        if (s >= RK_ERROR) return finish(c, s);
    } else {
        /* Co-Simulation: the step made the discrete changes; what remains is the next time event */
        c->next_defined = query_next_event(c, &c->next_time_s);
        ei.next_event_time_defined = c->next_defined;
        ei.next_event_time = c->next_time_s;
        ei.terminate_simulation = model_terminated(c->model);
    }
    /* Each pointer may be NULL: the host does not want that value (FMI 3.0, 3.2.2). */
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = ei.new_discrete_states_needed ? fmi3True : fmi3False;
    if (terminateSimulation) *terminateSimulation = ei.terminate_simulation ? fmi3True : fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = ei.nominals_changed ? fmi3True : fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = ei.values_changed ? fmi3True : fmi3False;
    if (nextEventTimeDefined) *nextEventTimeDefined = ei.next_event_time_defined ? fmi3True : fmi3False;
    if (nextEventTime) *nextEventTime = ei.next_event_time_defined ? ei.next_event_time : 0.0;
    return (fmi3Status)s;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    BEGIN_TYPE("fmi3EnterContinuousTimeMode", S_EVENT, 1);
    c->state = S_CONT;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    BEGIN_TYPE("fmi3EnterStepMode", S_EVENT, 0);
    c->state = S_STEP;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    int enter = 0, term = 0, s;
    (void)noSetFMUStatePriorToCurrentPoint; /* states are plain copies: nothing to release */
    BEGIN_TYPE("fmi3CompletedIntegratorStep", S_CONT, 1);
    if (!enterEventMode) return refuse_null(c, "fmi3CompletedIntegratorStep", "enterEventMode", 1);
    if (!terminateSimulation) return refuse_null(c, "fmi3CompletedIntegratorStep", "terminateSimulation", 1);
    s = model_me_step_completed(c->model, &enter, &term);
    if (s >= RK_ERROR) return finish(c, s);
    *enterEventMode = enter ? fmi3True : fmi3False;
    *terminateSimulation = term ? fmi3True : fmi3False;
    return (fmi3Status)s;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    char a[32];
    int s;
    BEGIN_TYPE("fmi3SetTime", S_EVENT | S_CONT, 1);
    if (!isfinite(time)) {
        fmt_d(time, a);
        LOG_ERR(c, "fmi3SetTime: time = %s must be finite", a);
        return finish(c, RK_ERROR);
    }
    s = model_me_set_time(c->model, time);
    if (s >= RK_ERROR) return finish(c, s);
    c->x.time_s = time;
    return (fmi3Status)s;
}

static int check_count(Inst *c, const char *fn, size_t n, size_t want) {
    if (n == want) return 1;
    LOG_ERR(c, "%s: the array's size %lu differs from this FMU's %lu", fn, (unsigned long)n, (unsigned long)want);
    return 0;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    BEGIN_TYPE("fmi3SetContinuousStates", S_CONT, 1);
    if (!check_count(c, "fmi3SetContinuousStates", nContinuousStates, c->nx)) return finish(c, RK_ERROR);
    if (nContinuousStates == 0) return fmi3OK;
    if (!continuousStates) return refuse_null(c, "fmi3SetContinuousStates", "continuousStates", nContinuousStates);
    return finish(c, model_me_set_states(c->model, continuousStates));
}

#define ME_ARRAY(NAME, MASK, COUNT, MODEL_FN)                                            \
    fmi3Status NAME(fmi3Instance instance, fmi3Float64 values[], size_t n) {             \
        BEGIN_TYPE(#NAME, MASK, 1);                                                      \
        if (!check_count(c, #NAME, n, c->COUNT)) return finish(c, RK_ERROR);             \
        if (n == 0) return fmi3OK;                                                       \
        if (!values) return refuse_null(c, #NAME, "the array", n);                       \
        return finish(c, MODEL_FN(c->model, values));                                    \
    }

ME_ARRAY(fmi3GetContinuousStateDerivatives, S_EVENT | S_CONT | S_TERMINATED | S_ERROR, nx, model_me_derivatives)
ME_ARRAY(fmi3GetEventIndicators, S_INIT | S_EVENT | S_CONT | S_TERMINATED | S_ERROR, nz, model_me_indicators)
ME_ARRAY(fmi3GetContinuousStates, S_INIT | S_EVENT | S_CONT | S_TERMINATED | S_ERROR, nx, model_me_get_states)
ME_ARRAY(fmi3GetNominalsOfContinuousStates, M_ANY_BUT_FATAL, nx, model_me_nominals)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    BEGIN("fmi3GetNumberOfEventIndicators", M_ANY_BUT_FATAL);
    if (!nEventIndicators) return refuse_null(c, "fmi3GetNumberOfEventIndicators", "nEventIndicators", 1);
    *nEventIndicators = c->nz;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    BEGIN("fmi3GetNumberOfContinuousStates", M_ANY_BUT_FATAL);
    if (!nContinuousStates) return refuse_null(c, "fmi3GetNumberOfContinuousStates", "nContinuousStates", 1);
    *nContinuousStates = c->nx;
    return fmi3OK;
}

/* ---- Co-Simulation ---- */

/* An indicator's crossing from z0 to z1: a change of sign, or reaching 0 from either side. */
static int crossed(const Inst *c, const double *z0, const double *z1) {
    size_t i;
    for (i = 0; i < c->nz; i++)
        if ((z0[i] > 0.0 && z1[i] <= 0.0) || (z0[i] < 0.0 && z1[i] >= 0.0)) return 1;
    return 0;
}

/* From the saved start state (c->work, at t), the model stepped to t + dt; RK_* */
static int restep(Inst *c, double t, double dt) {
    int s = model_set_state(c->model, c->work);
    if (s >= RK_ERROR) return s;
    return model_do_step(c->model, t, dt);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    double t = currentCommunicationPoint, h = communicationStepSize, end;
    int s, early = 0, event = 0, saved = 0;
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN_TYPE("fmi3DoStep", S_STEP, 0);
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return refuse_null(c, "fmi3DoStep", "an output argument (eventHandlingNeeded, terminateSimulation, "
                           "earlyReturn or lastSuccessfulTime)", 1);
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    *lastSuccessfulTime = c->x.time_s;
    if (rk_check_step(&c->x, &c->lg, "fmi3DoStep", "fmi3EnterInitializationMode", t, h) != RK_OK)
        return finish(c, RK_ERROR);
    end = t + h;
    if (!c->early_return_allowed) {
        s = model_do_step(c->model, t, h);
    } else {
        /* a time event of the model inside the step: the step ends on it */
        if (c->next_defined && c->next_time_s > t + rk_time_tolerance(t) && c->next_time_s < end - rk_time_tolerance(end)) {
            end = c->next_time_s;
            early = event = 1;
        }
        s = model_get_state(c->model, c->work);
        saved = s < RK_ERROR;
        if (s < RK_ERROR && c->nz) s = model_me_indicators(c->model, c->z0);
        if (s < RK_ERROR) s = model_do_step(c->model, t, end - t);
        if (s <= RK_WARNING && c->nz && c->nx && !model_terminated(c->model) && model_me_indicators(c->model, c->z1) < RK_ERROR
            && crossed(c, c->z0, c->z1)) {
            /* bisection: hi stays on the far side of the first crossing */
            double lo = t, hi = end, eps = 1e-12 * (fabs(end) > 1.0 ? fabs(end) : 1.0);
            int k;
            for (k = 0; k < 200 && hi - lo > eps && s <= RK_WARNING; k++) {
                double mid = 0.5 * (lo + hi);
                if (mid <= lo || mid >= hi) break;
                s = restep(c, t, mid - t);
                if (s > RK_WARNING) break;
                if (model_me_indicators(c->model, c->z1) >= RK_ERROR) { s = RK_ERROR; break; }
                if (crossed(c, c->z0, c->z1)) hi = mid;
                else lo = mid;
            }
            if (s <= RK_WARNING && hi < end) {
                s = restep(c, t, hi - t);
                end = hi;
                early = 1;
            }
            event = 1;
        }
    }
    if (s <= RK_WARNING) {
        c->x.time_s = end;
        if (c->early_return_allowed) {
            double tn;
            int nd = query_next_event(c, &tn);
            /* a new or moved time event is an event for the master to hear of */
            if (nd != c->next_defined || (nd && tn != c->next_time_s)) event = 1;
        }
        *earlyReturn = early ? fmi3True : fmi3False;
        *eventHandlingNeeded = (event && c->event_mode_used) ? fmi3True : fmi3False;
        *terminateSimulation = model_terminated(c->model) ? fmi3True : fmi3False;
        *lastSuccessfulTime = end;
        return (fmi3Status)s;
    }
    if (s == RK_DISCARD) {
        /* the time stays at t (the state too when it was saved); the host may retry or restore a state */
        if (saved) model_set_state(c->model, c->work);
        return fmi3Discard;
    }
    return finish(c, s);
}
