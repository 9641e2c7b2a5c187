/*
 * rocketfmu's FMU binary (binaries/linux64/<model>.so of RocketFMU, Recovery and the FMUs that
 * `rocketfmu fmu build --rocket` makes): FMI 2.0 co-simulation in C over the model's Python slave.
 *
 * The slave is the entry script's pythonfmu Fmi2Slave subclass; this file calls its methods
 * (setup_experiment, do_step, get_real, ...) directly through libpython's C API.  It replaces
 * pythonfmu 0.7's own C++ binary, which
 *   - needs libpython's symbols in the process, which a C or C++ host does not have
 *     ("undefined symbol: _Py_NoneStruct");
 *   - destroys its global interpreter state twice at process exit (a C++ static destructor, then
 *     its own fini function through the dangling pointer): valgrind shows the read of freed
 *     memory in every run, and a heap corrupted at exit ("corrupted double-linked list") in some;
 *   - passes NULL log categories and the message as a printf format, reports only fmi2Fatal, and
 *     drops errors when debug logging is off.
 * This binary depends on nothing but libc and libdl.  It
 *   - finds a usable libpython (ROCKETFMU_LIBPYTHON if set, alone; else the build interpreter's,
 *     named in resources/rocketfmu_loader.cfg, then libpython3.13 .. 3.11 on the host's library
 *     path), loads it, or uses the one already in the process (a Python host), and checks its
 *     version (>= 3.11).  If none is usable, fmi2Instantiate returns NULL after logging what it
 *     searched.  An interpreter it starts is never finalized (CPython cannot be restarted safely);
 *   - logs every message with a category, as data; errors and warnings reach the host's logger
 *     even with debug logging off; a call during which the model logged an error returns
 *     fmi2Error; a Python exception is fmi2Error with its message, after which the instance
 *     refuses every call but fmi2FreeInstance and fmi2Reset;
 *   - checks what FMI 2.0 asks of a host before any Python runs: fmi2Instantiate refuses a GUID other
 *     than the modelDescription's and a resource location that is not a local file: URI of an existing
 *     folder; fmi2SetupExperiment a start or stop time that is not finite (or a stop before the start);
 *     fmi2DoStep a step size that is not finite and > 0, a step that does not start at the instance's
 *     time or ends past the experiment's stop time (see fmi2DoStep).  Each is fmi2Error with one
 *     logged line naming the values, and changes nothing in the instance.
 * libpython is used through the stable C API functions only (looked up with dlsym, no macros
 * that touch object internals), so one binary serves Python 3.11 to 3.13.
 *
 * The FMI 2.0 types and signatures below are written from the FMI 2.0 standard.
 */

#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>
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

#define EXPORT __attribute__((visibility("default")))

static char searched[4096];

static void say(const fmi2CallbackFunctions* cb, fmi2String name, fmi2Status status, const char* fmt, ...)
{
    char buf[8192];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (cb != NULL && cb->logger != NULL)
        cb->logger(cb->componentEnvironment, name ? name : "", status,
                   status >= fmi2Error ? "logStatusError" : (status == fmi2Warning ? "logStatusWarning" : "logAll"),
                   "%s", buf);
    else
        fprintf(stderr, "%s: %s\n", name ? name : "rocketfmu", buf);
}

static void append_searched(const char* what)
{
    size_t n = strlen(searched);
    snprintf(searched + n, sizeof searched - n, "%s%s", n ? ", " : "", what);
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

static void* python_handle; /* where libpython's symbols are */
static int build_python;     /* it is the build interpreter's (resources/rocketfmu_loader.cfg) */
static int started_here;     /* this library started the interpreter (a C or C++ host) */

static int load_python(const char* resources, const fmi2CallbackFunctions* cb, fmi2String name)
{
    char found[64];
    searched[0] = '\0';
    void* have = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (python_handle != NULL) return 1;
    if (have != NULL) { /* a Python host: its interpreter is the one to use */
        const char* (*gv)(void) = (const char* (*)(void))dlsym(RTLD_DEFAULT, "Py_GetVersion");
        if (!python_version_ok(gv, found, sizeof found)) {
            say(cb, name, fmi2Error, "rocketfmu loader: the host's Python is %s; RocketFMU needs Python 3.11 or "
                "newer", found);
            return 0;
        }
        python_handle = RTLD_DEFAULT;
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
        /* never unloaded: a started interpreter stays for the process's life */
        void* h = dlopen(candidates[i], RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
        if (h == NULL) continue;
        const char* (*gv)(void) = (const char* (*)(void))dlsym(h, "Py_GetVersion");
        if (!python_version_ok(gv, found, sizeof found)) {
            char note[128];
            snprintf(note, sizeof note, "(found Python %s, too old)", found);
            append_searched(note);
            dlclose(h);
            continue;
        }
        /* The build interpreter's library: its standard library is under its prefix, and the build
         * environment's packages (netCDF4 for ERA5 weather, say) are usable where they still are. */
        if (have_cfg && i == 0) {
            if (getenv("PYTHONHOME") == NULL && cfg_value(resources, "pythonhome", home, sizeof home))
                setenv("PYTHONHOME", home, 0);
            build_python = 1;
        }
        python_handle = h;
        return 1;
    }
    say(cb, name, fmi2Error, "rocketfmu loader: no usable Python 3.11+ library (libpython) found; searched: %s. "
        "Install Python 3.11 or newer with its shared library (e.g. Debian's libpython3.11), or put its folder "
        "on LD_LIBRARY_PATH", searched);
    return 0;
}

/* ------------------------------------------------------------------ libpython, by dlsym */

typedef struct PyObj PyObject; /* opaque */
typedef long Py_ssize_t_;

static struct {
    int ready;
    int (*IsInitialized)(void);
    void (*InitializeEx)(int);
    void* (*EvalSaveThread)(void);
    int (*GILEnsure)(void);
    void (*GILRelease)(int);
    PyObject* (*ImportModule)(const char*);
    PyObject* (*GetAttrString)(PyObject*, const char*);
    int (*SetAttr)(PyObject*, PyObject*, PyObject*);
    PyObject* (*Call)(PyObject*, PyObject*, PyObject*);
    PyObject* (*TupleNew)(Py_ssize_t_);
    int (*TupleSetItem)(PyObject*, Py_ssize_t_, PyObject*);
    PyObject* (*ListNew)(Py_ssize_t_);
    int (*ListSetItem)(PyObject*, Py_ssize_t_, PyObject*);
    PyObject* (*ListGetItem)(PyObject*, Py_ssize_t_); /* borrowed */
    Py_ssize_t_ (*ListSize)(PyObject*);
    int (*ListSetSlice)(PyObject*, Py_ssize_t_, Py_ssize_t_, PyObject*);
    int (*ListInsert)(PyObject*, Py_ssize_t_, PyObject*);
    PyObject* (*SequenceGetItem)(PyObject*, Py_ssize_t_);
    PyObject* (*TupleGetItem)(PyObject*, Py_ssize_t_); /* borrowed */
    Py_ssize_t_ (*SequenceSize)(PyObject*);
    PyObject* (*FloatFromDouble)(double);
    double (*FloatAsDouble)(PyObject*);
    PyObject* (*LongFromLong)(long);
    long (*LongAsLong)(PyObject*);
    PyObject* (*BoolFromLong)(long);
    int (*IsTrue)(PyObject*);
    PyObject* (*UnicodeFromString)(const char*);
    const char* (*UnicodeAsUTF8)(PyObject*);
    PyObject* (*BytesFromStringAndSize)(const char*, Py_ssize_t_);
    int (*BytesAsStringAndSize)(PyObject*, char**, Py_ssize_t_*);
    PyObject* (*ErrOccurred)(void);
    void (*ErrFetch)(PyObject**, PyObject**, PyObject**);
    void (*ErrNormalize)(PyObject**, PyObject**, PyObject**);
    void (*ErrClear)(void);
    PyObject* (*ObjectStr)(PyObject*);
    void (*IncRef)(PyObject*);
    void (*DecRef)(PyObject*);
    PyObject* (*SysGetObject)(const char*); /* borrowed */
    PyObject* (*DictNew)(void);
    int (*DictSetItemString)(PyObject*, const char*, PyObject*);
    PyObject* None;
} py;

static int bind_python(void* h, const fmi2CallbackFunctions* cb, fmi2String name)
{
    if (py.ready) return 1;
#define PYSYM(field, sym)                                                                              \
    do {                                                                                               \
        *(void**)(&py.field) = dlsym(h, sym);                                                          \
        if (py.field == NULL) {                                                                        \
            say(cb, name, fmi2Error, "rocketfmu: the Python library lacks %s", sym);                   \
            return 0;                                                                                  \
        }                                                                                              \
    } while (0)
    PYSYM(IsInitialized, "Py_IsInitialized");
    PYSYM(InitializeEx, "Py_InitializeEx");
    PYSYM(EvalSaveThread, "PyEval_SaveThread");
    PYSYM(GILEnsure, "PyGILState_Ensure");
    PYSYM(GILRelease, "PyGILState_Release");
    PYSYM(ImportModule, "PyImport_ImportModule");
    PYSYM(GetAttrString, "PyObject_GetAttrString");
    PYSYM(SetAttr, "PyObject_SetAttr");
    PYSYM(Call, "PyObject_Call");
    PYSYM(TupleNew, "PyTuple_New");
    PYSYM(TupleSetItem, "PyTuple_SetItem");
    PYSYM(ListNew, "PyList_New");
    PYSYM(ListSetItem, "PyList_SetItem");
    PYSYM(ListGetItem, "PyList_GetItem");
    PYSYM(ListSize, "PyList_Size");
    PYSYM(ListSetSlice, "PyList_SetSlice");
    PYSYM(ListInsert, "PyList_Insert");
    PYSYM(SequenceGetItem, "PySequence_GetItem");
    PYSYM(TupleGetItem, "PyTuple_GetItem");
    PYSYM(SequenceSize, "PySequence_Size");
    PYSYM(FloatFromDouble, "PyFloat_FromDouble");
    PYSYM(FloatAsDouble, "PyFloat_AsDouble");
    PYSYM(LongFromLong, "PyLong_FromLong");
    PYSYM(LongAsLong, "PyLong_AsLong");
    PYSYM(BoolFromLong, "PyBool_FromLong");
    PYSYM(IsTrue, "PyObject_IsTrue");
    PYSYM(UnicodeFromString, "PyUnicode_FromString");
    PYSYM(UnicodeAsUTF8, "PyUnicode_AsUTF8");
    PYSYM(BytesFromStringAndSize, "PyBytes_FromStringAndSize");
    PYSYM(BytesAsStringAndSize, "PyBytes_AsStringAndSize");
    PYSYM(ErrOccurred, "PyErr_Occurred");
    PYSYM(ErrFetch, "PyErr_Fetch");
    PYSYM(ErrNormalize, "PyErr_NormalizeException");
    PYSYM(ErrClear, "PyErr_Clear");
    PYSYM(ObjectStr, "PyObject_Str");
    PYSYM(IncRef, "Py_IncRef");
    PYSYM(DecRef, "Py_DecRef");
    PYSYM(SysGetObject, "PySys_GetObject");
    PYSYM(DictNew, "PyDict_New");
    PYSYM(DictSetItemString, "PyDict_SetItemString");
    PYSYM(None, "_Py_NoneStruct");
#undef PYSYM
    py.ready = 1;
    return 1;
}

static void decref(PyObject* o)
{
    if (o != NULL) py.DecRef(o);
}

static PyObject* none(void)
{
    py.IncRef(py.None);
    return py.None;
}
/* ------------------------------------------------------------------ the instance */

enum { M_SETUP, M_ENTER, M_EXIT, M_TERMINATE, M_STEP, M_GET_R, M_GET_I, M_GET_B, M_GET_S, M_SET_R, M_SET_I,
       M_SET_B, M_SET_S, M_GET_STATE, M_SET_STATE, N_METHODS };
static const char* METHOD_NAMES[N_METHODS] = {
    "setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "terminate", "do_step",
    "get_real", "get_integer", "get_boolean", "get_string", "set_real", "set_integer", "set_boolean", "set_string",
    "_get_fmu_state", "_set_fmu_state"};

typedef struct {
    fmi2CallbackFunctions host;   /* the host's callbacks */
    char name[256];
    char resources[4096];
    int visible;
    int host_logging;             /* the host's debug-logging switch */
    int call_error;               /* the model logged an error during the current call */
    int dead;                     /* an exception or a failed initialization: only free or reset */
    PyObject* cls;                /* the slave class */
    PyObject* obj;                /* its instance */
    PyObject* queue;              /* obj.log_queue, drained after every call */
    PyObject* method[N_METHODS];  /* bound methods, looked up once */
    PyObject* strings;            /* the last get_string result: its UTF-8 buffers live as long */
    double last_time;             /* the instance's time (s): the start time of fmi2SetupExperiment (0 before
                                   * it), then the end of each accepted doStep; carried by FMU states */
    int stop_defined;             /* fmi2SetupExperiment gave a stop time */
    double stop_time;             /* that stop time (s) */
    /* Reads of outputs served from one fetch per step (fast_get): the slave's optional
     * _fmi_output_map() gives each output's (value reference, index in the tuple that
     * _fmi_output_values() returns, kind 0 Real / 1 Integer / 2 Boolean). */
    PyObject* outvals;            /* bound _fmi_output_values, NULL: every read goes to Python */
    size_t map_n;                 /* entries of map_idx and map_kind: the largest reference + 1 */
    int* map_idx;                 /* by value reference: index into vals, or -1 */
    signed char* map_kind;        /* by value reference: kind, or -1 */
    int nvals;                    /* length of the values tuple */
    signed char* val_kind;        /* by tuple index: kind, or -1 (not an output read here) */
    double* vals;                 /* the values at the last fetch (Integer and Boolean as doubles) */
    int vals_valid;               /* vals are current: cleared by every other call (ENTER, reset) */
    /* Real inputs set without the slave's set_real (fast_set): its optional _fmi_input_map() gives
     * each as (value reference, attribute name), an attribute that do_step reads. */
    size_t in_n;                  /* entries of in_name: the largest reference + 1 */
    PyObject** in_name;           /* by value reference: the attribute's name (str), or NULL */
} Instance;

/* Forward the slave's queued log messages (pythonfmu LogMsg: status, category, msg) to the host. */
static void drain(Instance* I)
{
    if (I->queue == NULL) return;
    Py_ssize_t_ n = py.ListSize(I->queue);
    if (n <= 0) {
        if (n < 0) py.ErrClear();
        return;
    }
    for (Py_ssize_t_ i = 0; i < n; i++) {
        PyObject* m = py.ListGetItem(I->queue, i);
        PyObject* st = m ? py.GetAttrString(m, "status") : NULL;
        PyObject* cat = m ? py.GetAttrString(m, "category") : NULL;
        PyObject* msg = m ? py.GetAttrString(m, "msg") : NULL;
        long status = st ? py.LongAsLong(st) : (long)fmi2Error;
        if (status < fmi2OK || status > fmi2Pending) status = fmi2Error;
        const char* c = (cat && cat != py.None) ? py.UnicodeAsUTF8(cat) : NULL;
        PyObject* text = msg ? py.ObjectStr(msg) : NULL;
        const char* t = text ? py.UnicodeAsUTF8(text) : NULL;
        if (py.ErrOccurred()) py.ErrClear();
        if (status >= fmi2Error) I->call_error = 1;
        if ((I->host_logging || status >= fmi2Warning) && I->host.logger != NULL) {
            if (c == NULL || c[0] == '\0')
                c = status >= fmi2Error ? "logStatusError" : (status == fmi2Warning ? "logStatusWarning" : "logAll");
            I->host.logger(I->host.componentEnvironment, I->name, (fmi2Status)status, c, "%s", t ? t : "");
        }
        decref(st); decref(cat); decref(msg); decref(text);
    }
    if (py.ListSetSlice(I->queue, 0, n, NULL) < 0) py.ErrClear();
}

/* The pending Python exception as one message for the host ("ValueError: ..."), with the
 * traceback when the host has debug logging on; clears it. */
static void report_exception(Instance* I, const char* where)
{
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    py.ErrFetch(&type, &value, &tb);
    py.ErrNormalize(&type, &value, &tb);
    char text[8192] = "";
    PyObject* tname = type ? py.GetAttrString(type, "__name__") : NULL;
    PyObject* s = value ? py.ObjectStr(value) : NULL;
    const char* a = tname ? py.UnicodeAsUTF8(tname) : NULL;
    const char* b = s ? py.UnicodeAsUTF8(s) : NULL;
    snprintf(text, sizeof text, "%s: %s: %s", where, a ? a : "exception", b ? b : "");
    decref(tname); decref(s);
    if (I->host_logging && type != NULL) {
        PyObject* mod = py.ImportModule("traceback");
        PyObject* fmt = mod ? py.GetAttrString(mod, "format_exception") : NULL;
        PyObject* args = py.TupleNew(3);
        if (fmt && args) {
            PyObject* parts[3] = {type, value ? value : py.None, tb ? tb : py.None};
            for (int i = 0; i < 3; i++) { py.IncRef(parts[i]); py.TupleSetItem(args, i, parts[i]); }
            PyObject* lines = py.Call(fmt, args, NULL);
            Py_ssize_t_ n = lines ? py.SequenceSize(lines) : 0;
            size_t len = strlen(text);
            snprintf(text + len, sizeof text - len, "\n");
            for (Py_ssize_t_ i = 0; i < n; i++) {
                PyObject* line = py.SequenceGetItem(lines, i);
                const char* l = line ? py.UnicodeAsUTF8(line) : NULL;
                len = strlen(text);
                if (l) snprintf(text + len, sizeof text - len, "%s", l);
                decref(line);
            }
            decref(lines);
        }
        decref(args); decref(fmt); decref(mod);
    }
    decref(type); decref(value); decref(tb);
    if (py.ErrOccurred()) py.ErrClear();
    say(&I->host, I->name, fmi2Error, "%s", text);
}

static void drop_map(Instance* I)
{
    decref(I->outvals); I->outvals = NULL;
    free(I->map_idx); I->map_idx = NULL;
    free(I->map_kind); I->map_kind = NULL;
    free(I->val_kind); I->val_kind = NULL;
    free(I->vals); I->vals = NULL;
    I->map_n = 0; I->nvals = 0; I->vals_valid = 0;
    for (size_t v = 0; v < I->in_n; v++) decref(I->in_name[v]);
    free(I->in_name); I->in_name = NULL; I->in_n = 0;
}

/* The slave's input map (see Instance.in_name), with the GIL held; none without
 * _fmi_input_map or when it is malformed: then every set goes to the slave's set_real. */
static void load_input_map(Instance* I)
{
    PyObject* fn = py.GetAttrString(I->obj, "_fmi_input_map");
    PyObject* args = fn ? py.TupleNew(0) : NULL;
    PyObject* map = args ? py.Call(fn, args, NULL) : NULL;
    Py_ssize_t_ n = map ? py.SequenceSize(map) : -1;
    long vr_max = -1;
    int ok = n > 0;
    for (Py_ssize_t_ i = 0; ok && i < n; i++) {
        PyObject* row = py.SequenceGetItem(map, i);
        PyObject* x = row ? py.SequenceGetItem(row, 0) : NULL;
        long vr = x ? py.LongAsLong(x) : -1;
        decref(x); decref(row);
        if (py.ErrOccurred() || vr < 0 || vr > 1000000) ok = 0;
        else if (vr > vr_max) vr_max = vr;
    }
    if (ok) {
        I->in_n = (size_t)vr_max + 1;
        I->in_name = calloc(I->in_n, sizeof(PyObject*));
        ok = I->in_name != NULL;
    }
    for (Py_ssize_t_ i = 0; ok && i < n; i++) {
        PyObject* row = py.SequenceGetItem(map, i);
        PyObject* x = row ? py.SequenceGetItem(row, 0) : NULL;
        PyObject* name = row ? py.SequenceGetItem(row, 1) : NULL;
        long vr = x ? py.LongAsLong(x) : -1;
        decref(x); decref(row);
        if (name == NULL || py.UnicodeAsUTF8(name) == NULL || vr < 0 || (size_t)vr >= I->in_n) {
            decref(name);
            ok = 0;
            break;
        }
        decref(I->in_name[vr]);
        I->in_name[vr] = name; /* owned */
    }
    decref(map); decref(args); decref(fn);
    if (py.ErrOccurred()) py.ErrClear();
    if (!ok && I->in_name != NULL) {
        for (size_t v = 0; v < I->in_n; v++) decref(I->in_name[v]);
        free(I->in_name); I->in_name = NULL; I->in_n = 0;
    }
}

/* The slave's output map (see Instance.outvals), with the GIL held; none when the slave has no
 * _fmi_output_map (any pythonfmu slave) or it is malformed: then every read goes to Python. */
static void load_map(Instance* I)
{
    drop_map(I);
    PyObject* fn = py.GetAttrString(I->obj, "_fmi_output_map");
    PyObject* vals = fn ? py.GetAttrString(I->obj, "_fmi_output_values") : NULL;
    PyObject* args = vals ? py.TupleNew(0) : NULL;
    PyObject* map = args ? py.Call(fn, args, NULL) : NULL;
    Py_ssize_t_ n = map ? py.SequenceSize(map) : -1;
    long vr_max = -1, idx_max = -1;
    int ok = n > 0;
    for (int pass = 0; ok && pass < 2; pass++) {
        if (pass == 1) {
            I->map_n = (size_t)vr_max + 1;
            I->nvals = (int)idx_max + 1;
            I->map_idx = malloc(sizeof(int) * I->map_n);
            I->map_kind = malloc(I->map_n);
            I->val_kind = malloc((size_t)I->nvals);
            I->vals = calloc((size_t)I->nvals, sizeof(double));
            if (!I->map_idx || !I->map_kind || !I->val_kind || !I->vals) { ok = 0; break; }
            for (size_t v = 0; v < I->map_n; v++) { I->map_idx[v] = -1; I->map_kind[v] = -1; }
            for (int j = 0; j < I->nvals; j++) I->val_kind[j] = -1;
        }
        for (Py_ssize_t_ i = 0; ok && i < n; i++) {
            PyObject* row = py.SequenceGetItem(map, i);
            long f[3] = {-1, -1, -1};
            for (int k = 0; row && k < 3; k++) {
                PyObject* x = py.SequenceGetItem(row, k);
                f[k] = x ? py.LongAsLong(x) : -1;
                decref(x);
            }
            decref(row);
            if (py.ErrOccurred() || f[0] < 0 || f[0] > 1000000 || f[1] < 0 || f[1] > 10000 || f[2] < 0 || f[2] > 2) {
                ok = 0;
                break;
            }
            if (pass == 0) {
                if (f[0] > vr_max) vr_max = f[0];
                if (f[1] > idx_max) idx_max = f[1];
            } else {
                I->map_idx[f[0]] = (int)f[1];
                I->map_kind[f[0]] = (signed char)f[2];
                I->val_kind[f[1]] = (signed char)f[2];
            }
        }
    }
    decref(map); decref(args); decref(fn);
    if (py.ErrOccurred()) py.ErrClear();
    if (ok) I->outvals = vals;
    else { decref(vals); drop_map(I); }
    load_input_map(I);
}

/* Reads of n outputs of one kind from the values fetched once after each step: no Python when
 * they are current.  The fetch reads the tuple's items borrowed (PyTuple_GetItem: a tuple or a
 * NamedTuple; PySequence_GetItem cost 0.2 us an item on a NamedTuple, 4 us a fetch).  0: not served here (a reference that is no output of this kind, no map, no
 * model yet); the caller then asks the slave, which also reports what is wrong. */
static int fast_get(Instance* I, const fmi2ValueReference vr[], size_t n, int kind, void* out)
{
    if (I == NULL || I->outvals == NULL || I->dead || I->obj == NULL) return 0;
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= I->map_n || I->map_kind[vr[i]] != kind) return 0;
    if (!I->vals_valid) {
        int gil = py.GILEnsure();
        PyObject* args = py.TupleNew(0);
        PyObject* t = args ? py.Call(I->outvals, args, NULL) : NULL;
        int ok = t != NULL && t != py.None && py.SequenceSize(t) >= I->nvals;
        for (int j = 0; ok && j < I->nvals; j++) {
            if (I->val_kind[j] < 0) continue;
            PyObject* x = py.TupleGetItem(t, j);
            if (x == NULL) { ok = 0; break; }
            if (I->val_kind[j] == 0) I->vals[j] = py.FloatAsDouble(x);
            else if (I->val_kind[j] == 1) I->vals[j] = (double)py.LongAsLong(x);
            else { int b = py.IsTrue(x); I->vals[j] = b > 0 ? 1.0 : 0.0; if (b < 0) ok = 0; }
        }
        if (ok && py.ErrOccurred()) ok = 0;
        if (py.ErrOccurred()) py.ErrClear();
        decref(t); decref(args);
        drain(I);
        py.GILRelease(gil);
        if (!ok) return 0;
        I->vals_valid = 1;
    }
    for (size_t i = 0; i < n; i++) {
        double v = I->vals[I->map_idx[vr[i]]];
        if (kind == 0) ((fmi2Real*)out)[i] = v;
        else if (kind == 1) ((fmi2Integer*)out)[i] = (fmi2Integer)v;
        else ((fmi2Boolean*)out)[i] = v != 0.0;
    }
    return 1;
}

static void drop_slave(Instance* I)
{
    drop_map(I);
    for (int i = 0; i < N_METHODS; i++) { decref(I->method[i]); I->method[i] = NULL; }
    decref(I->queue); I->queue = NULL;
    decref(I->strings); I->strings = NULL;
    decref(I->obj); I->obj = NULL;
}

/* A new slave object (fmi2Instantiate, fmi2Reset); with the GIL held. */
static int make_slave(Instance* I)
{
    drop_slave(I);
    PyObject* args = py.TupleNew(0);
    PyObject* kw = py.DictNew();
    PyObject* a = py.UnicodeFromString(I->name);
    PyObject* b = py.UnicodeFromString(I->resources);
    PyObject* c = py.BoolFromLong(I->visible);
    int ok = args && kw && a && b && c && py.DictSetItemString(kw, "instance_name", a) == 0 &&
             py.DictSetItemString(kw, "resources", b) == 0 && py.DictSetItemString(kw, "visible", c) == 0;
    decref(a); decref(b); decref(c);
    if (ok) I->obj = py.Call(I->cls, args, kw);
    decref(args); decref(kw);
    if (I->obj == NULL) {
        report_exception(I, "rocketfmu: creating the model");
        return 0;
    }
    I->queue = py.GetAttrString(I->obj, "log_queue");
    for (int i = 0; I->queue && i < N_METHODS; i++) {
        I->method[i] = py.GetAttrString(I->obj, METHOD_NAMES[i]);
        if (I->method[i] == NULL) break;
    }
    if (I->queue == NULL || I->method[N_METHODS - 1] == NULL) {
        report_exception(I, "rocketfmu: the model's slave lacks pythonfmu's methods");
        drop_slave(I);
        return 0;
    }
    load_map(I);
    drain(I);
    return 1;
}

/* ------------------------------------------------------------------ calls into the slave */

#define ENTER(c)                                                                                   \
    Instance* I = (Instance*)(c);                                                                   \
    if (I == NULL) return fmi2Error;                                                                \
    if (I->dead || I->obj == NULL) {                                                                \
        say(&I->host, I->name, fmi2Error, "rocketfmu: this instance failed earlier; free it "       \
            "(fmi2FreeInstance) and instantiate a new one");                                        \
        return fmi2Error;                                                                           \
    }                                                                                               \
    int gil_ = py.GILEnsure();                                                                      \
    I->call_error = 0;                                                                              \
    I->vals_valid = 0

#define LEAVE(status) do { fmi2Status s_ = (status); drain(I); py.GILRelease(gil_); \
                           return (I->call_error && s_ <= fmi2Warning) ? fmi2Error : s_; } while (0)

/* Call a bound method with a tuple of new references (stolen); the result (new) or NULL after
 * reporting the exception (the instance is then dead). */
static PyObject* invoke(Instance* I, int m, int n, PyObject** items)
{
    PyObject* args = py.TupleNew(n);
    int complete = args != NULL;
    for (int i = 0; i < n; i++) {
        if (!complete || items[i] == NULL) { /* out of memory: no call with a hole in its arguments */
            complete = 0;
            decref(items[i]);
            continue;
        }
        py.TupleSetItem(args, i, items[i]);
    }
    PyObject* r = complete ? py.Call(I->method[m], args, NULL) : NULL;
    decref(args);
    if (r == NULL) {
        char where[128];
        snprintf(where, sizeof where, "rocketfmu: %s raised", METHOD_NAMES[m]);
        drain(I);
        report_exception(I, where);
        I->dead = 1;
    }
    return r;
}

static fmi2Status simple(Instance* I, int m)
{
    PyObject* r = invoke(I, m, 0, NULL);
    if (r == NULL) return fmi2Error;
    decref(r);
    return fmi2OK;
}

static PyObject* vr_list(const fmi2ValueReference vr[], size_t n)
{
    PyObject* l = py.ListNew((Py_ssize_t_)n);
    for (size_t i = 0; l && i < n; i++) py.ListSetItem(l, (Py_ssize_t_)i, py.LongFromLong((long)vr[i]));
    return l;
}

/* get_*: the slave's list of n values, or NULL (reported). */
static PyObject* get_values(Instance* I, int m, const fmi2ValueReference vr[], size_t n)
{
    PyObject* arg = vr_list(vr, n);
    PyObject* r = invoke(I, m, 1, &arg);
    if (r == NULL) return NULL;
    Py_ssize_t_ got = py.SequenceSize(r);
    if (got != (Py_ssize_t_)n) {
        if (py.ErrOccurred()) py.ErrClear();
        say(&I->host, I->name, fmi2Error, "rocketfmu: %s returned %ld values for %lu references",
            METHOD_NAMES[m], (long)got, (unsigned long)n);
        decref(r);
        return NULL;
    }
    return r;
}
/* ------------------------------------------------------------------ the FMI functions */

EXPORT const char* fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char* fmi2GetVersion(void) { return "2.0"; }

static pthread_mutex_t init_lock = PTHREAD_MUTEX_INITIALIZER;

/* The interpreter, started here when the host has none (released at once: every call takes the
 * GIL with PyGILState_Ensure, from whichever thread the host calls). */
static void start_python(void)
{
    pthread_mutex_lock(&init_lock);
    if (!py.IsInitialized()) {
        py.InitializeEx(0); /* 0: the host keeps its signal handlers */
        py.EvalSaveThread();
        started_here = 1;
    }
    pthread_mutex_unlock(&init_lock);
}

/* In an interpreter started here from the build interpreter's library: the build environment's
 * site-packages (resources/rocketfmu_loader.cfg 'sitepackages', ':'-separated) that still exist,
 * added with site.addsitedir (after the FMU's own resources on sys.path).  With the GIL held. */
static void add_build_site(Instance* I)
{
    static int done;
    char dirs[8192];
    if (done || !started_here || !build_python || !cfg_value(I->resources, "sitepackages", dirs, sizeof dirs)) return;
    done = 1;
    PyObject* site = py.ImportModule("site");
    PyObject* add = site ? py.GetAttrString(site, "addsitedir") : NULL;
    for (char* d = strtok(dirs, ":"); add != NULL && d != NULL; d = strtok(NULL, ":")) {
        if (access(d, R_OK) != 0) continue; /* moved to another machine: not there */
        PyObject* args = py.TupleNew(1);
        PyObject* r = NULL;
        if (args != NULL) {
            py.TupleSetItem(args, 0, py.UnicodeFromString(d));
            r = py.Call(add, args, NULL);
        }
        decref(r);
        decref(args);
    }
    if (py.ErrOccurred()) py.ErrClear();
    decref(add);
    decref(site);
}

/* The slave class: module from resources/slavemodule.txt (pythonfmu's builder), class from
 * resources/rocketfmu_loader.cfg; the resources folder first on sys.path. */
static PyObject* find_class(Instance* I)
{
    char path[4200], module[512] = "", klass[512] = "";
    snprintf(path, sizeof path, "%s/slavemodule.txt", I->resources);
    FILE* f = fopen(path, "r");
    if (f != NULL) {
        if (fgets(module, sizeof module, f) == NULL) module[0] = '\0';
        fclose(f);
        module[strcspn(module, "\r\n")] = '\0';
    }
    if (!cfg_value(I->resources, "slave_class", klass, sizeof klass)) {
        /* the class is named like the model identifier: this library's file name */
        Dl_info info;
        if (dladdr((void*)&find_class, &info) && info.dli_fname != NULL) {
            const char* base = strrchr(info.dli_fname, '/');
            snprintf(klass, sizeof klass, "%s", base ? base + 1 : info.dli_fname);
            char* dot = strchr(klass, '.');
            if (dot != NULL) *dot = '\0';
        }
    }
    if (klass[0] == '\0' || module[0] == '\0') {
        say(&I->host, I->name, fmi2Error, "rocketfmu: %s is missing or empty: the FMU is damaged; rebuild it "
            "(rocketfmu fmu build)", path);
        return NULL;
    }
    PyObject* sys_path = py.SysGetObject("path");
    PyObject* dir = py.UnicodeFromString(I->resources);
    if (sys_path == NULL || dir == NULL || py.ListInsert(sys_path, 0, dir) < 0) {
        decref(dir);
        report_exception(I, "rocketfmu: sys.path");
        return NULL;
    }
    decref(dir);
    add_build_site(I);
    PyObject* mod = py.ImportModule(module);
    if (mod == NULL) {
        char where[4700];
        snprintf(where, sizeof where, "rocketfmu: importing the model's module %s from %s", module, I->resources);
        report_exception(I, where);
        return NULL;
    }
    PyObject* cls = py.GetAttrString(mod, klass);
    decref(mod);
    if (cls == NULL) report_exception(I, "rocketfmu: the model's class");
    return cls;
}

/* ------------------------------------------------------------------ checks of fmi2Instantiate */

/* The local folder that fmuResourceLocation names (FMI 2.0: a URI, RFC 3986, of the unzipped FMU's
 * resources folder): file:///path, file://localhost/path or file:/path, %XX escapes decoded, trailing
 * slashes dropped.  0 with the reason in why when it is NULL, not a file: URI of this machine, or no
 * existing folder. */
static int resource_folder(fmi2String uri, char* out, size_t size, char* why, size_t whysize)
{
    out[0] = '\0';
    if (uri == NULL) {
        snprintf(why, whysize, "fmuResourceLocation is NULL; this FMU needs the file: URI of its unzipped "
                 "resources folder");
        return 0;
    }
    const char* p = uri;
    if (strncasecmp(p, "file:", 5) != 0) {
        snprintf(why, whysize, "fmuResourceLocation = '%.4000s' is not a file: URI; this FMU needs the file: URI "
                 "of its unzipped resources folder (e.g. file:///tmp/fmu/resources)", uri);
        return 0;
    }
    p += 5;
    if (strncmp(p, "//", 2) == 0) { /* an authority: empty or localhost only */
        p += 2;
        if (strncasecmp(p, "localhost", 9) == 0 && (p[9] == '/' || p[9] == '\0')) p += 9;
        if (*p != '/') {
            snprintf(why, whysize, "fmuResourceLocation = '%.4000s' names another host; this FMU needs a local "
                     "file: URI (file:///path)", uri);
            return 0;
        }
    }
    if (*p != '/') {
        snprintf(why, whysize, "fmuResourceLocation = '%.4000s' is not an absolute file: URI (file:///path)", uri);
        return 0;
    }
    size_t j = 0;
    for (size_t i = 0; p[i] && j + 1 < size; i++) {
        if (p[i] == '%' && p[i + 1] && p[i + 2]) {
            char hex[3] = {p[i + 1], p[i + 2], 0};
            out[j++] = (char)strtol(hex, NULL, 16);
            i += 2;
        } else {
            out[j++] = p[i];
        }
    }
    out[j] = '\0';
    size_t n = strlen(out);
    while (n > 1 && out[n - 1] == '/') out[--n] = '\0';
    struct stat st;
    if (stat(out, &st) != 0 || !S_ISDIR(st.st_mode)) {
        snprintf(why, whysize, "fmuResourceLocation = '%.2000s': no folder %.2000s (the FMU's unzipped resources "
                 "folder must exist)", uri, out);
        return 0;
    }
    return 1;
}

/* The guid attribute of the fmiModelDescription element of the file at path, into out; 0 when the
 * file cannot be read or has none.  A small scanner of that one start tag, not an XML parser. */
static int model_guid(const char* path, char* out, size_t size)
{
    FILE* f = fopen(path, "rb");
    if (f == NULL) return 0;
    char* text = NULL;
    long len = -1;
    if (fseek(f, 0, SEEK_END) == 0) len = ftell(f);
    if (len > 0 && len < (64L << 20) && fseek(f, 0, SEEK_SET) == 0) text = malloc((size_t)len + 1);
    if (text != NULL && fread(text, 1, (size_t)len, f) != (size_t)len) { free(text); text = NULL; }
    fclose(f);
    if (text == NULL) return 0;
    text[len] = '\0';
    int found = 0;
    const char* p = strstr(text, "<fmiModelDescription");
    if (p != NULL) p += strlen("<fmiModelDescription");
    while (p != NULL && !found) {
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') p++;
        if (*p == '\0' || *p == '>' || *p == '/') break;
        const char* name = p;
        while (*p && *p != '=' && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n' && *p != '>') p++;
        size_t nlen = (size_t)(p - name);
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') p++;
        if (*p != '=') break;
        p++;
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') p++;
        char q = *p;
        if (q != '"' && q != '\'') break;
        const char* value = ++p;
        while (*p && *p != q) p++;
        if (*p != q) break;
        if (nlen == 4 && strncmp(name, "guid", 4) == 0) {
            snprintf(out, size, "%.*s", (int)(p - value), value);
            found = 1;
        }
        p++;
    }
    free(text);
    return found;
}

/* fmi2Instantiate's fmuGUID against the FMU's guid: the 'guid' line of resources/rocketfmu_loader.cfg
 * (written at build from the modelDescription: fmu_build/build.py record_guid), else the guid of the
 * modelDescription.xml next to the resources folder (the unzipped FMU's root; a host may unzip only
 * binaries/ and resources/, as fmpy's simulate_fmu does).  pythonfmu's slave cannot check it (it makes
 * a new uuid1 per instance).  0, reported, when the GUID is NULL or differs; where neither can be
 * read the GUID is not checked (a warning). */
static int guid_matches(fmi2String guid, const char* resources, const fmi2CallbackFunctions* cb,
                        fmi2String name)
{
    char path[4200], want[512];
    if (guid == NULL) {
        say(cb, name, fmi2Error, "rocketfmu: fmi2Instantiate refused: fmuGUID is NULL; pass the guid of the FMU's "
            "modelDescription.xml");
        return 0;
    }
    snprintf(path, sizeof path, "%s/rocketfmu_loader.cfg", resources);
    int have = cfg_value(resources, "guid", want, sizeof want) && want[0] != '\0';
    if (!have) {
        snprintf(path, sizeof path, "%s", resources);
        char* slash = strrchr(path, '/');
        if (slash != NULL) snprintf(slash + 1, sizeof path - (size_t)(slash + 1 - path), "modelDescription.xml");
        have = slash != NULL && model_guid(path, want, sizeof want);
    }
    if (!have) {
        say(cb, name, fmi2Warning, "rocketfmu: fmuGUID '%.400s' not checked: no guid in %s/rocketfmu_loader.cfg nor "
            "in %s (an FMU built before these checks, unzipped in part?)", guid, resources, path);
        return 1;
    }
    if (strcmp(guid, want) != 0) {
        say(cb, name, fmi2Error, "rocketfmu: fmi2Instantiate refused: fmuGUID = '%.400s' is not this FMU's guid "
            "'%s' (%s): the host's model description belongs to another FMU or another build of it", guid, want,
            path);
        return 0;
    }
    return 1;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn)
{
    char resources[4096];
    char why[4400];
    if (!resource_folder(fmuResourceLocation, resources, sizeof resources, why, sizeof why)) {
        say(functions, instanceName, fmi2Error, "rocketfmu: fmi2Instantiate refused: %s", why);
        return NULL;
    }
    if (!guid_matches(fmuGUID, resources, functions, instanceName)) return NULL;
    if (fmuType != fmi2CoSimulation) {
        say(functions, instanceName, fmi2Error, "rocketfmu: this FMU is co-simulation only (fmuType %d asked)",
            (int)fmuType);
        return NULL;
    }
    if (!load_python(resources, functions, instanceName)) return NULL;
    if (!bind_python(python_handle, functions, instanceName)) return NULL;
    start_python();
    Instance* I = (Instance*)calloc(1, sizeof(Instance));
    if (I == NULL) return NULL;
    if (functions != NULL) I->host = *functions;
    snprintf(I->name, sizeof I->name, "%s", instanceName ? instanceName : "");
    snprintf(I->resources, sizeof I->resources, "%s", resources);
    I->visible = visible ? 1 : 0;
    I->host_logging = loggingOn ? 1 : 0;
    setenv("ROCKETFMU_LOADER", "1", 1); /* the slaves report errors by log message, never by exception */
    int gil = py.GILEnsure();
    I->cls = find_class(I);
    int ok = I->cls != NULL && make_slave(I);
    if (!ok) {
        decref(I->cls);
        py.GILRelease(gil);
        say(functions, instanceName, fmi2Error, "rocketfmu: the model could not be instantiated (see the messages "
            "above)");
        free(I);
        return NULL;
    }
    py.GILRelease(gil);
    return I;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    Instance* I = (Instance*)c;
    if (I == NULL) return;
    int gil = py.GILEnsure();
    drop_slave(I);
    decref(I->cls);
    py.GILRelease(gil);
    free(I);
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
    if (!isfinite(start) || (stopDefined && (!isfinite(stop) || stop < start))) {
        say(&I->host, I->name, fmi2Error, "rocketfmu: fmi2SetupExperiment refused: startTime = %.16g s, stopTime = "
            "%.16g s (%s); startTime must be finite and a defined stopTime finite and >= startTime", start, stop,
            stopDefined ? "defined" : "not defined");
        LEAVE(fmi2Error);
    }
    PyObject* a[3] = {py.FloatFromDouble(start), stopDefined ? py.FloatFromDouble(stop) : none(),
                      tolDefined ? py.FloatFromDouble(tol) : none()};
    PyObject* r = invoke(I, M_SETUP, 3, a);
    decref(r);
    if (r != NULL) {
        I->last_time = start;
        I->stop_defined = stopDefined ? 1 : 0;
        I->stop_time = stop;
    }
    LEAVE(r ? fmi2OK : fmi2Error);
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { ENTER(c); LEAVE(simple(I, M_ENTER)); }

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ENTER(c);
    fmi2Status s = simple(I, M_EXIT);
    drain(I);
    if (s >= fmi2Error || I->call_error) I->dead = 1; /* no model to step: free it (or reset) */
    LEAVE(s);
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) { ENTER(c); LEAVE(simple(I, M_TERMINATE)); }

EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    Instance* I = (Instance*)c;
    if (I == NULL || I->cls == NULL) return fmi2Error;
    int gil_ = py.GILEnsure();
    I->call_error = 0;
    I->dead = 0;
    int ok = make_slave(I);
    if (!ok) I->dead = 1;
    I->last_time = 0.0; /* back to the instantiated state: no experiment set up */
    I->stop_defined = 0;
    LEAVE(ok ? fmi2OK : fmi2Error);
}

/* get_real/get_integer/get_boolean into the host's array: 'r' doubles, 'i' and 'b' ints. */
static fmi2Status get_numbers(Instance* I, int m, const fmi2ValueReference vr[], size_t n, char kind, void* out)
{
    PyObject* r = get_values(I, m, vr, n);
    if (r == NULL) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        PyObject* x = py.SequenceGetItem(r, (Py_ssize_t_)i);
        if (kind == 'r') ((fmi2Real*)out)[i] = x ? py.FloatAsDouble(x) : 0.0;
        else if (kind == 'i') ((fmi2Integer*)out)[i] = x ? (fmi2Integer)py.LongAsLong(x) : 0;
        else ((fmi2Boolean*)out)[i] = (x && py.IsTrue(x) > 0) ? 1 : 0;
        decref(x);
    }
    decref(r);
    if (py.ErrOccurred() == NULL) return fmi2OK;
    py.ErrClear();
    say(&I->host, I->name, fmi2Error, "rocketfmu: %s returned a value of the wrong type", METHOD_NAMES[m]);
    return fmi2Error;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    if (fast_get((Instance*)c, vr, n, 0, v)) return fmi2OK;
    ENTER(c);
    LEAVE(get_numbers(I, M_GET_R, vr, n, 'r', v));
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{
    if (fast_get((Instance*)c, vr, n, 1, v)) return fmi2OK;
    ENTER(c);
    LEAVE(get_numbers(I, M_GET_I, vr, n, 'i', v));
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{
    if (fast_get((Instance*)c, vr, n, 2, v)) return fmi2OK;
    ENTER(c);
    LEAVE(get_numbers(I, M_GET_B, vr, n, 'b', v));
}

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    /* Empty strings first: a host that reads them after an error status (ecos does, after a failed
     * instantiation) gets "" rather than whatever its array held. */
    for (size_t i = 0; v != NULL && i < n; i++) v[i] = "";
    ENTER(c);
    PyObject* r = get_values(I, M_GET_S, vr, n);
    if (r == NULL) LEAVE(fmi2Error);
    /* The strings' UTF-8 buffers belong to the list's str objects: keep the list until the next
     * call (FMI 2.0: valid until the next call to this instance). */
    PyObject* keep = py.ListNew((Py_ssize_t_)n);
    int bad = keep == NULL;
    for (size_t i = 0; !bad && i < n; i++) {
        PyObject* x = py.SequenceGetItem(r, (Py_ssize_t_)i);
        const char* s = x ? py.UnicodeAsUTF8(x) : NULL;
        if (s == NULL) { bad = 1; decref(x); break; }
        v[i] = s;
        py.ListSetItem(keep, (Py_ssize_t_)i, x); /* steals x */
    }
    if (bad) {
        if (py.ErrOccurred()) py.ErrClear();
        say(&I->host, I->name, fmi2Error, "rocketfmu: get_string returned a non-string");
        decref(keep);
        keep = NULL;
    }
    decref(I->strings);
    I->strings = keep;
    decref(r);
    LEAVE(bad ? fmi2Error : fmi2OK);
}

static fmi2Status set_values(Instance* I, int m, const fmi2ValueReference vr[], size_t n, PyObject* values)
{
    PyObject* a[2] = {vr_list(vr, n), values};
    PyObject* r = invoke(I, m, 2, a);
    decref(r);
    return r ? fmi2OK : fmi2Error;
}

/* Sets of n Real inputs straight into the slave's attributes (Instance.in_name); 0 when a
 * reference is not such an input: then the slave's set_real takes them all (and names what is wrong). */
static int fast_set(Instance* I, const fmi2ValueReference vr[], size_t n, const fmi2Real v[], fmi2Status* status)
{
    if (I->in_name == NULL) return 0;
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= I->in_n || I->in_name[vr[i]] == NULL) return 0;
    *status = fmi2OK;
    for (size_t i = 0; i < n; i++) {
        PyObject* f = py.FloatFromDouble(v[i]);
        int r = f ? py.SetAttr(I->obj, I->in_name[vr[i]], f) : -1;
        decref(f);
        if (r < 0) {
            report_exception(I, "rocketfmu: setting an input");
            *status = fmi2Error;
            break;
        }
    }
    return 1;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    ENTER(c);
    fmi2Status fs;
    if (fast_set(I, vr, n, v, &fs)) LEAVE(fs);
    PyObject* l = py.ListNew((Py_ssize_t_)n);
    for (size_t i = 0; l && i < n; i++) py.ListSetItem(l, (Py_ssize_t_)i, py.FloatFromDouble(v[i]));
    LEAVE(set_values(I, M_SET_R, vr, n, l));
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{
    ENTER(c);
    PyObject* l = py.ListNew((Py_ssize_t_)n);
    for (size_t i = 0; l && i < n; i++) py.ListSetItem(l, (Py_ssize_t_)i, py.LongFromLong((long)v[i]));
    LEAVE(set_values(I, M_SET_I, vr, n, l));
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{
    ENTER(c);
    PyObject* l = py.ListNew((Py_ssize_t_)n);
    for (size_t i = 0; l && i < n; i++) py.ListSetItem(l, (Py_ssize_t_)i, py.BoolFromLong(v[i] ? 1 : 0));
    LEAVE(set_values(I, M_SET_B, vr, n, l));
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{
    ENTER(c);
    PyObject* l = py.ListNew((Py_ssize_t_)n);
    for (size_t i = 0; l && i < n; i++) {
        PyObject* s = py.UnicodeFromString(v[i] ? v[i] : "");
        if (s == NULL) { /* not UTF-8 */
            py.ErrClear();
            say(&I->host, I->name, fmi2Error, "rocketfmu: string value %lu (valueReference %u) is not UTF-8",
                (unsigned long)i, vr[i]);
            decref(l);
            LEAVE(fmi2Error);
        }
        py.ListSetItem(l, (Py_ssize_t_)i, s);
    }
    LEAVE(set_values(I, M_SET_S, vr, n, l));
}

/* An FMU state: the slave's state object (a Python reference) and the instance's time, which
 * fmi2SetFMUstate restores with it (fmi2DoStep's time check).  Serialized as STATE_HEAD_BYTES of
 * header ("RFMS", version 1, the time as a double of this machine) and the slave's bytes. */
#define STATE_MAGIC 0x534d4652u /* "RFMS" */
#define STATE_HEAD_BYTES 16
typedef struct {
    unsigned magic;
    PyObject* obj;
    double time;
} State;

static State* state_of(Instance* I, fmi2FMUstate s)
{
    State* S = (State*)s;
    if (S == NULL || S->magic != STATE_MAGIC) {
        say(&I->host, I->name, fmi2Error, "rocketfmu: the FMU state %p is not one of this FMU's states", s);
        return NULL;
    }
    return S;
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* s)
{
    ENTER(c);
    if (s == NULL) { say(&I->host, I->name, fmi2Error, "rocketfmu: fmi2GetFMUstate with a NULL pointer"); LEAVE(fmi2Error); }
    State* S = NULL;
    if (*s != NULL && (S = state_of(I, *s)) == NULL) LEAVE(fmi2Error); /* FMI 2.0: a given state is overwritten */
    PyObject* st = invoke(I, M_GET_STATE, 0, NULL);
    if (st == NULL) LEAVE(fmi2Error);
    if (S == NULL) {
        S = (State*)calloc(1, sizeof(State));
        if (S == NULL) { decref(st); say(&I->host, I->name, fmi2Error, "rocketfmu: out of memory"); LEAVE(fmi2Error); }
        S->magic = STATE_MAGIC;
        *s = S;
    }
    decref(S->obj);
    S->obj = st;
    S->time = I->last_time;
    LEAVE(fmi2OK);
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    ENTER(c);
    if (s == NULL) { say(&I->host, I->name, fmi2Error, "rocketfmu: fmi2SetFMUstate with a NULL state"); LEAVE(fmi2Error); }
    State* S = state_of(I, s);
    if (S == NULL) LEAVE(fmi2Error);
    py.IncRef(S->obj);
    PyObject* a[1] = {S->obj};
    PyObject* r = invoke(I, M_SET_STATE, 1, a);
    decref(r);
    drain(I);
    if (r != NULL && !I->call_error) I->last_time = S->time; /* the slave took it (not refused) */
    LEAVE(r ? fmi2OK : fmi2Error);
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* s)
{
    Instance* I = (Instance*)c;
    if (I == NULL || s == NULL) return fmi2Error;
    if (*s != NULL) {
        State* S = state_of(I, *s);
        if (S == NULL) return fmi2Error;
        int gil = py.GILEnsure();
        decref(S->obj);
        py.GILRelease(gil);
        S->magic = 0;
        free(S);
        *s = NULL;
    }
    return fmi2OK;
}

/* The slave class's _fmu_state_to_bytes(state) (new reference) or NULL, reported. */
static PyObject* state_bytes(Instance* I, fmi2FMUstate s)
{
    State* S = s ? state_of(I, s) : NULL;
    PyObject* f = S ? py.GetAttrString(I->cls, "_fmu_state_to_bytes") : NULL;
    PyObject* args = f ? py.TupleNew(1) : NULL;
    PyObject* r = NULL;
    if (f && args) {
        py.IncRef(S->obj);
        py.TupleSetItem(args, 0, S->obj);
        r = py.Call(f, args, NULL);
    }
    decref(args); decref(f);
    if (r == NULL) {
        if (py.ErrOccurred()) report_exception(I, "rocketfmu: serializing the FMU state");
        else if (s == NULL) say(&I->host, I->name, fmi2Error, "rocketfmu: no FMU state to serialize");
    }
    return r;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t* size)
{
    ENTER(c);
    PyObject* b = state_bytes(I, s);
    char* data = NULL;
    Py_ssize_t_ n = 0;
    int ok = b && py.BytesAsStringAndSize(b, &data, &n) == 0;
    if (!ok && py.ErrOccurred()) report_exception(I, "rocketfmu: FMU state bytes");
    if (ok) *size = STATE_HEAD_BYTES + (size_t)n;
    decref(b);
    LEAVE(ok ? fmi2OK : fmi2Error);
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte out[], size_t size)
{
    ENTER(c);
    PyObject* b = state_bytes(I, s);
    char* data = NULL;
    Py_ssize_t_ n = 0;
    int ok = b && py.BytesAsStringAndSize(b, &data, &n) == 0;
    if (!ok && py.ErrOccurred()) report_exception(I, "rocketfmu: FMU state bytes");
    if (ok && STATE_HEAD_BYTES + (size_t)n > size) {
        say(&I->host, I->name, fmi2Error, "rocketfmu: the serialized FMU state needs %lu bytes; %lu given",
            (unsigned long)(STATE_HEAD_BYTES + (size_t)n), (unsigned long)size);
        ok = 0;
    }
    if (ok) {
        unsigned head[2] = {STATE_MAGIC, 1u};
        memcpy(out, head, 8);
        memcpy(out + 8, &((State*)s)->time, 8);
        memcpy(out + STATE_HEAD_BYTES, data, (size_t)n);
    }
    decref(b);
    LEAVE(ok ? fmi2OK : fmi2Error);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte in[], size_t size, fmi2FMUstate* s)
{
    ENTER(c);
    unsigned head[2] = {0, 0};
    if (in != NULL && size >= STATE_HEAD_BYTES) memcpy(head, in, 8);
    if (s == NULL || head[0] != STATE_MAGIC || head[1] != 1u) {
        say(&I->host, I->name, fmi2Error, "rocketfmu: fmi2DeSerializeFMUstate: these %lu bytes are not a state "
            "serialized by this FMU (fmi2SerializeFMUstate)", (unsigned long)size);
        LEAVE(fmi2Error);
    }
    State* S = NULL;
    if (*s != NULL && (S = state_of(I, *s)) == NULL) LEAVE(fmi2Error);
    PyObject* f = py.GetAttrString(I->cls, "_fmu_state_from_bytes");
    PyObject* args = py.TupleNew(1);
    PyObject* b = py.BytesFromStringAndSize(in + STATE_HEAD_BYTES, (Py_ssize_t_)(size - STATE_HEAD_BYTES));
    PyObject* r = NULL;
    if (f && args && b) {
        py.TupleSetItem(args, 0, b);
        b = NULL;
        r = py.Call(f, args, NULL);
    }
    decref(b); decref(args); decref(f);
    if (r == NULL) {
        report_exception(I, "rocketfmu: deserializing the FMU state");
        LEAVE(fmi2Error);
    }
    if (S == NULL) {
        S = (State*)calloc(1, sizeof(State));
        if (S == NULL) { decref(r); say(&I->host, I->name, fmi2Error, "rocketfmu: out of memory"); LEAVE(fmi2Error); }
        S->magic = STATE_MAGIC;
        *s = S;
    }
    decref(S->obj);
    S->obj = r;
    memcpy(&S->time, in + 8, 8);
    LEAVE(fmi2OK);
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

/* The tolerance (s) of fmi2DoStep's time checks at time x (s): 1e-9 * max(1, |x|) + 1e-12.  A host
 * that counts its time as t0 + n h rather than t += h differs from the instance's sum by rounding
 * only (n ulps, far below this); fmpy steps up to a stop time within math.isclose's 1e-9. */
static double time_tolerance(double x)
{
    double a = x < 0.0 ? -x : x;
    return 1e-9 * (a > 1.0 ? a : 1.0) + 1e-12;
}
#define TIME_TOLERANCE_TEXT "1e-9 * max(1, |t|) + 1e-12 s"

/* fmi2DoStep refuses, with fmi2Error and one logged line naming the values, before the model sees it:
 *  - a communicationStepSize that is not finite or <= 0 (FMI 2.0 section 4.2.2: it must be > 0);
 *  - a currentCommunicationPoint that is not the instance's time (the startTime of fmi2SetupExperiment,
 *    0 without one, then t + h of each accepted step; fmi2SetFMUstate restores the state's time)
 *    beyond time_tolerance of it;
 *  - a step ending (t + h) past the stopTime of fmi2SetupExperiment (when defined) beyond
 *    time_tolerance of it.
 * A refused step changes nothing.  FMI 2.0 (section 2.1.3, fmi2Error) lets a host go on after fmi2Error
 * only by fmi2SetFMUstate to a state saved before, fmi2Reset or fmi2FreeInstance; this instance accepts
 * those, and also a correct doStep from its time (it is not put in an error state). */
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior)
{
    (void)noPrior;
    ENTER(c);
    if (!isfinite(h) || h <= 0.0) {
        say(&I->host, I->name, fmi2Error, "rocketfmu: fmi2DoStep refused: communicationStepSize = %.16g s at "
            "currentCommunicationPoint = %.16g s; it must be finite and > 0", h, t);
        LEAVE(fmi2Error);
    }
    double now = I->last_time, off = t - now;
    if (!((off < 0.0 ? -off : off) <= time_tolerance(now))) { /* also refuses a NaN t */
        say(&I->host, I->name, fmi2Error, "rocketfmu: fmi2DoStep refused: currentCommunicationPoint = %.16g s is "
            "not this instance's time %.16g s (the startTime, then the end of each accepted step; tolerance "
            TIME_TOLERANCE_TEXT ")", t, now);
        LEAVE(fmi2Error);
    }
    if (I->stop_defined && t + h - I->stop_time > time_tolerance(I->stop_time)) {
        say(&I->host, I->name, fmi2Error, "rocketfmu: fmi2DoStep refused: the step of %.16g s from %.16g s ends at "
            "%.16g s, past the stopTime %.16g s of fmi2SetupExperiment (tolerance " TIME_TOLERANCE_TEXT ")", h, t,
            t + h, I->stop_time);
        LEAVE(fmi2Error);
    }
    PyObject* a[2] = {py.FloatFromDouble(t), py.FloatFromDouble(h)};
    PyObject* r = invoke(I, M_STEP, 2, a);
    if (r == NULL) LEAVE(fmi2Error);
    int done = py.IsTrue(r);
    decref(r);
    if (done < 0) { py.ErrClear(); done = 0; }
    if (done) I->last_time = t + h;
    /* False: the slave refused the step, with a message (a bad input): fmi2Discard, the host may
     * mend the input and go on from the last successful time. */
    LEAVE(done ? fmi2OK : fmi2Discard);
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; /* doStep never returns pending */ }

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status* v)
{
    (void)c; (void)k; (void)v;
    return fmi2Discard; /* only defined after fmi2Pending, which this FMU never returns */
}

EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real* v)
{
    Instance* I = (Instance*)c;
    if (I == NULL || v == NULL) return fmi2Error;
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = I->last_time;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer* v)
{
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean* v)
{
    Instance* I = (Instance*)c;
    if (I == NULL || v == NULL) return fmi2Error;
    if (k != fmi2Terminated) return fmi2Discard;
    *v = 0; /* a refused step can be retried once its input is mended */
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String* v)
{
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
