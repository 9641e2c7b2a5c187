/* NullFMU: the smallest well-behaved FMI 2.0 co-simulation FMU, the floor of what a host costs per
 * communication step.  fmi2DoStep only advances the time.  Compiled against fmpy's copies of the
 * FMI 2.0 headers (bench/native/null_fmu.py, tests/fmu/test_native_toolchain.py).
 *
 * Variables (value references are per type in FMI 2.0):
 *   Real    0..7  outputs y0..y7: y0 = time (s), y1 = offset, y2 = count, y3 = flag,
 *                 y4 = length of label (characters), y5..y7 = 0
 *   Real    8     parameter offset (tunable before initialization only), start 0
 *   Integer 0     parameter count, start 0
 *   Boolean 0     parameter flag, start false
 *   String  0     parameter label, start "" (at most NULL_LABEL_MAX - 1 bytes)
 *
 * It checks what the standard lets an FMU check (state machine, NULL pointers, unknown value
 * references, NaN and infinite values, step sizes, communication points, serialized bytes) and
 * answers fmi2Error with a logged message; it never crashes on such input, which the fuzzing host
 * (tests/fmu/native_host/host.c --fuzz) checks under valgrind. */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef NULL_GUID
#define NULL_GUID "{6d1c7c1e-0c1f-4c55-9b1a-000000000001}"
#endif
#define NULL_LABEL_MAX 256
#define NULL_MAGIC 0x4e554c4cu /* "NULL": first word of every FMU state this binary made */
#define NULL_STATE_VERSION 1u

typedef enum { S_INSTANTIATED, S_INIT, S_STEP, S_TERMINATED, S_ERROR } Phase;

/* Everything an FMU state copies: plain bytes, no pointers. */
typedef struct {
    unsigned magic, version;
    double time_s, offset;
    int count, flag;
    int phase;
    char label[NULL_LABEL_MAX];
} Core;

typedef struct {
    Core core;
    double start_s, stop_s;
    int stop_defined, logging_on;
    char name[64];
    fmi2CallbackFunctions cb;
} Instance;

/* Why these value references: see the table at the top. */
#define NREAL_OUT 8
#define VR_OFFSET 8

static void logf_(Instance *in, fmi2Status st, const char *cat, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    if (!in || !in->cb.logger) return;
    if (!in->logging_on && st == fmi2OK) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    /* The message is passed as an argument of "%s" so a '%' in it is not a format directive. */
    in->cb.logger(in->cb.componentEnvironment, in->name, st, cat, "%s", msg);
}

static fmi2Status fail(Instance *in, const char *fn, const char *fmt, const char *detail)
{
    char msg[400];
    snprintf(msg, sizeof msg, fmt, detail ? detail : "");
    logf_(in, fmi2Error, "logStatusError", "%s: %s", fn, msg);
    return fmi2Error;
}

/* The phases in which a function may be called (bit per Phase). */
#define P(x) (1u << (x))
static int allowed(Instance *in, const char *fn, unsigned mask)
{
    static const char *names[] = {"instantiated", "initialization mode", "step mode", "terminated", "error"};
    if (!in) return 0;
    if (mask & P(in->core.phase)) return 1;
    logf_(in, fmi2Error, "logStatusError", "%s: not allowed in %s", fn, names[in->core.phase]);
    return 0;
}

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

static void defaults(Core *c)
{
    memset(c, 0, sizeof *c);
    c->magic = NULL_MAGIC;
    c->version = NULL_STATE_VERSION;
    c->phase = S_INSTANTIATED;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                                          fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    Instance *in;
    (void)resourceLocation; (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    if (!instanceName || !guid || fmuType != fmi2CoSimulation || strcmp(guid, NULL_GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "?", fmi2Error,
                              "logStatusError", "fmi2Instantiate: needs an instance name, fmuType "
                              "fmi2CoSimulation and GUID %s", NULL_GUID);
        return NULL;
    }
    in = (Instance *)functions->allocateMemory(1, sizeof *in);
    if (!in) return NULL;
    memset(in, 0, sizeof *in);
    in->cb = *functions;
    in->logging_on = loggingOn ? 1 : 0;
    snprintf(in->name, sizeof in->name, "%s", instanceName);
    defaults(&in->core);
    return in;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (in) in->cb.freeMemory(in);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                                           const fmi2String categories[])
{
    Instance *in = (Instance *)c;
    if (!in) return fmi2Error;
    if (n > 0 && !categories) return fail(in, "fmi2SetDebugLogging", "categories is NULL%s", NULL);
    in->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *in = (Instance *)c;
    (void)toleranceDefined; (void)tolerance;
    if (!allowed(in, "fmi2SetupExperiment", P(S_INSTANTIATED))) return fmi2Error;
    if (!isfinite(startTime)) return fail(in, "fmi2SetupExperiment", "startTime must be finite%s", NULL);
    if (stopTimeDefined && !(stopTime >= startTime))
        return fail(in, "fmi2SetupExperiment", "stopTime must be >= startTime%s", NULL);
    in->start_s = startTime;
    in->core.time_s = startTime;
    in->stop_defined = stopTimeDefined ? 1 : 0;
    in->stop_s = stopTime;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2EnterInitializationMode", P(S_INSTANTIATED))) return fmi2Error;
    in->core.phase = S_INIT;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2ExitInitializationMode", P(S_INIT))) return fmi2Error;
    in->core.phase = S_STEP;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2Terminate", P(S_STEP))) return fmi2Error;
    in->core.phase = S_TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!in) return fmi2Error;
    defaults(&in->core);
    in->start_s = 0;
    in->stop_defined = 0;
    return fmi2OK;
}

#define ANY_BUT_ERROR (P(S_INSTANTIATED) | P(S_INIT) | P(S_STEP) | P(S_TERMINATED))
#define BEFORE_STEP (P(S_INSTANTIATED) | P(S_INIT))

static int args_ok(Instance *in, const char *fn, const void *vr, size_t nvr, const void *value)
{
    if (nvr > 0 && (!vr || !value)) {
        fail(in, fn, "vr or value is NULL with nvr > 0%s", NULL);
        return 0;
    }
    return 1;
}

static fmi2Status unknown(Instance *in, const char *fn, unsigned vr)
{
    char d[32];
    snprintf(d, sizeof d, "%u", vr);
    return fail(in, fn, "no variable of this type has value reference %s", d);
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    if (!allowed(in, "fmi2GetReal", ANY_BUT_ERROR) || !args_ok(in, "fmi2GetReal", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case 0: value[i] = in->core.time_s; break;
        case 1: case VR_OFFSET: value[i] = in->core.offset; break;
        case 2: value[i] = in->core.count; break;
        case 3: value[i] = in->core.flag; break;
        case 4: value[i] = (double)strlen(in->core.label); break;
        case 5: case 6: case 7: value[i] = 0.0; break;
        default: return unknown(in, "fmi2GetReal", vr[i]);
        }
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    if (!allowed(in, "fmi2GetInteger", ANY_BUT_ERROR) || !args_ok(in, "fmi2GetInteger", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] != 0) return unknown(in, "fmi2GetInteger", vr[i]);
        value[i] = in->core.count;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    if (!allowed(in, "fmi2GetBoolean", ANY_BUT_ERROR) || !args_ok(in, "fmi2GetBoolean", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] != 0) return unknown(in, "fmi2GetBoolean", vr[i]);
        value[i] = in->core.flag ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    if (!allowed(in, "fmi2GetString", ANY_BUT_ERROR) || !args_ok(in, "fmi2GetString", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] != 0) return unknown(in, "fmi2GetString", vr[i]);
        value[i] = in->core.label;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    if (!allowed(in, "fmi2SetReal", BEFORE_STEP) || !args_ok(in, "fmi2SetReal", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] < NREAL_OUT) return fail(in, "fmi2SetReal", "y0..y7 are outputs%s", NULL);
        if (vr[i] != VR_OFFSET) return unknown(in, "fmi2SetReal", vr[i]);
        if (!isfinite(value[i])) return fail(in, "fmi2SetReal", "offset must be finite%s", NULL);
    }
    for (i = 0; i < nvr; i++) in->core.offset = value[i];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    if (!allowed(in, "fmi2SetInteger", BEFORE_STEP) || !args_ok(in, "fmi2SetInteger", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (vr[i] != 0) return unknown(in, "fmi2SetInteger", vr[i]);
    for (i = 0; i < nvr; i++) in->core.count = value[i];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    if (!allowed(in, "fmi2SetBoolean", BEFORE_STEP) || !args_ok(in, "fmi2SetBoolean", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] != 0) return unknown(in, "fmi2SetBoolean", vr[i]);
        if (value[i] != fmi2True && value[i] != fmi2False)
            return fail(in, "fmi2SetBoolean", "flag must be fmi2True (1) or fmi2False (0)%s", NULL);
    }
    for (i = 0; i < nvr; i++) in->core.flag = value[i];
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    if (!allowed(in, "fmi2SetString", BEFORE_STEP) || !args_ok(in, "fmi2SetString", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] != 0) return unknown(in, "fmi2SetString", vr[i]);
        if (!value[i]) return fail(in, "fmi2SetString", "label is a NULL string%s", NULL);
        if (strlen(value[i]) >= NULL_LABEL_MAX) return fail(in, "fmi2SetString", "label is longer than 255 bytes%s", NULL);
    }
    for (i = 0; i < nvr; i++) snprintf(in->core.label, sizeof in->core.label, "%s", value[i]);
    return fmi2OK;
}

/* ---- FMU states: a Core copy in host-allocated memory; serialized as the Core's bytes. */

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2GetFMUstate", ANY_BUT_ERROR)) return fmi2Error;
    if (!state) return fail(in, "fmi2GetFMUstate", "FMUstate is NULL%s", NULL);
    if (!*state) {
        *state = in->cb.allocateMemory(1, sizeof(Core));
        if (!*state) return fail(in, "fmi2GetFMUstate", "out of memory%s", NULL);
    } else if (((Core *)*state)->magic != NULL_MAGIC) {
        return fail(in, "fmi2GetFMUstate", "FMUstate was not made by this FMU%s", NULL);
    }
    memcpy(*state, &in->core, sizeof(Core));
    return fmi2OK;
}

static int core_valid(const Core *k)
{
    return k->magic == NULL_MAGIC && k->version == NULL_STATE_VERSION && isfinite(k->time_s) && isfinite(k->offset)
        && (k->flag == 0 || k->flag == 1) && k->phase >= S_INSTANTIATED && k->phase <= S_TERMINATED
        && memchr(k->label, 0, sizeof k->label) != NULL;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2SetFMUstate", ANY_BUT_ERROR)) return fmi2Error;
    if (!state || !core_valid((const Core *)state)) return fail(in, "fmi2SetFMUstate", "not a state of this FMU%s", NULL);
    memcpy(&in->core, state, sizeof(Core));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *in = (Instance *)c;
    if (!in) return fmi2Error;
    if (!state || !*state) return fmi2OK;
    in->cb.freeMemory(*state);
    *state = NULL;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2SerializedFMUstateSize", ANY_BUT_ERROR)) return fmi2Error;
    if (!state || !size) return fail(in, "fmi2SerializedFMUstateSize", "FMUstate or size is NULL%s", NULL);
    *size = sizeof(Core);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    Instance *in = (Instance *)c;
    if (!allowed(in, "fmi2SerializeFMUstate", ANY_BUT_ERROR)) return fmi2Error;
    if (!state || !bytes) return fail(in, "fmi2SerializeFMUstate", "FMUstate or buffer is NULL%s", NULL);
    if (size < sizeof(Core)) return fail(in, "fmi2SerializeFMUstate", "buffer too small%s", NULL);
    memcpy(bytes, state, sizeof(Core));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    Instance *in = (Instance *)c;
    Core k;
    if (!allowed(in, "fmi2DeSerializeFMUstate", ANY_BUT_ERROR)) return fmi2Error;
    if (!bytes || !state) return fail(in, "fmi2DeSerializeFMUstate", "buffer or FMUstate is NULL%s", NULL);
#ifndef NULL_INJECT_BUG /* defined only by the test that shows the fuzzing host finds a missing check */
    if (size != sizeof(Core)) return fail(in, "fmi2DeSerializeFMUstate", "wrong size of serialized state%s", NULL);
#endif
    memcpy(&k, bytes, sizeof k);
    if (!core_valid(&k)) return fail(in, "fmi2DeSerializeFMUstate", "bytes are not a state of this FMU%s", NULL);
    if (!*state) {
        *state = in->cb.allocateMemory(1, sizeof(Core));
        if (!*state) return fail(in, "fmi2DeSerializeFMUstate", "out of memory%s", NULL);
    }
    memcpy(*state, &k, sizeof k);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                                    const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return fail((Instance *)c, "fmi2GetDirectionalDerivative", "not provided%s", NULL);
}

/* ---- Co-simulation */

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail((Instance *)c, "fmi2SetRealInputDerivatives", "NullFMU has no inputs%s", NULL);
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail((Instance *)c, "fmi2GetRealOutputDerivatives", "not provided (maxOutputDerivativeOrder 0)%s", NULL);
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Instance *in = (Instance *)c;
    double tol;
    (void)noSetPrior;
    if (!allowed(in, "fmi2DoStep", P(S_STEP))) return fmi2Error;
    if (!(h > 0) || !isfinite(h)) return fail(in, "fmi2DoStep", "communicationStepSize must be finite and > 0%s", NULL);
    /* The communication point must be this instance's time (to rounding: 100 ulp of it). */
    tol = 100 * DBL_EPSILON * (fabs(in->core.time_s) > 1 ? fabs(in->core.time_s) : 1);
    if (!isfinite(t) || fabs(t - in->core.time_s) > tol)
        return fail(in, "fmi2DoStep", "currentCommunicationPoint is not the FMU's time%s", NULL);
    if (in->stop_defined && t + h > in->stop_s + tol)
        return fail(in, "fmi2DoStep", "the step ends after stopTime%s", NULL);
    in->core.time_s = t + h;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c)
{
    return fail((Instance *)c, "fmi2CancelStep", "no asynchronous step to cancel%s", NULL);
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return c ? fmi2Discard : fmi2Error; /* doStep never returns fmi2Pending */
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *in = (Instance *)c;
    if (!in) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || !value) return fmi2Discard;
    *value = in->core.time_s;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return c ? fmi2Discard : fmi2Error;
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (!c) return fmi2Error;
    if (s != fmi2Terminated || !value) return fmi2Discard;
    *value = fmi2False; /* NullFMU never ends a simulation itself */
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return c ? fmi2Discard : fmi2Error;
}
