/* See common.h. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "resources.h"

/* ---- logging ---- */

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
    if (n >= (int)sizeof small) { /* a long message: formatted again into a block of its size */
        msg = (char *)malloc((size_t)n + 1);
        if (msg) vsnprintf(msg, (size_t)n + 1, fmt, ap2);
        else msg = small; /* truncated rather than lost */
    }
    va_end(ap2);
    if (n < 0) snprintf(small, sizeof small, "(unprintable message: %s)", fmt);
    lg->log(lg->ctx, status, category, msg);
    if (msg != small) free(msg);
}

uint64_t rk_fnv1a64(const unsigned char *p, size_t n) {
    uint64_t h = 0xcbf29ce484222325ull;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

static const char *const CATEGORIES[RK_N_CATEGORIES] = {"logEvents", "logStatusWarning", "logStatusError", "logAll"};

static int category_index(const char *category) {
    int i;
    for (i = 0; category && i < RK_N_CATEGORIES; i++)
        if (strcmp(category, CATEGORIES[i]) == 0) return i;
    return -1;
}

int rk_log_wanted(unsigned categories, int status, const char *category) {
    int k;
    if (status >= RK_WARNING || (categories & RK_CAT_ALL_BIT)) return 1;
    k = category_index(category);
    return k >= 0 && (categories & (1u << k));
}

int rk_null_arg(const RkLogger *lg, const char *fn, const char *arg, size_t n) {
    rk_logf(lg, RK_ERROR, "logStatusError", "%s: %s is NULL with %lu values to transfer", fn, arg, (unsigned long)n);
    return RK_ERROR;
}

int rk_debug_logging(const RkLogger *lg, const char *fn, int on, size_t n, const char *const names[],
                     unsigned *categories) {
    unsigned bits = 0;
    size_t i;
    if (n > 0 && !names) return rk_null_arg(lg, fn, "categories", n);
    for (i = 0; i < n; i++) {
        int k = category_index(names[i]);
        if (k < 0) {
            rk_logf(lg, RK_ERROR, "logStatusError", "%s: unknown log category '%s' (known: logEvents, "
                    "logStatusWarning, logStatusError, logAll)", fn, names[i] ? names[i] : "(NULL)");
            return RK_ERROR;
        }
        bits |= 1u << k;
    }
    if (n == 0) bits = RK_CAT_EVERY;
    if (on) *categories = bits;
    else *categories &= ~bits;
    return RK_OK;
}

const char *rk_state_name(unsigned state, const char *const names[], int n) {
    int i;
    for (i = 0; i < n; i++)
        if (state == (1u << i)) return names[i];
    return "unknown";
}

void rk_log_refused_state(const RkLogger *lg, const char *fn, unsigned state, unsigned mask,
                          const char *const names[], int n) {
    char allowed[256];
    size_t used = 0;
    int i;
    allowed[0] = '\0';
    for (i = 0; i < n; i++)
        if (mask & (1u << i)) {
            int w = snprintf(allowed + used, sizeof allowed - used, "%s%s", used ? ", " : "", names[i]);
            if (w < 0 || (size_t)w >= sizeof allowed - used) break;
            used += (size_t)w;
        }
    rk_logf(lg, RK_ERROR, "logStatusError", "%s: not allowed in state %s (allowed in: %s)", fn,
            rk_state_name(state, names, n), allowed);
}

/* ---- the experiment ---- */
#define LOG_ERR(lg, ...) rk_logf(lg, RK_ERROR, "logStatusError", __VA_ARGS__)

static void fmt_d(double x, char *buf) { rk_format_double(x, buf, 32); }

double rk_time_tolerance(double t) { return 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0); }

int rk_experiment_setup(RkExperiment *x, const RkLogger *lg, const char *fn, int tolerance_defined,
                        double tolerance, double start_s, int stop_defined, double stop_s) {
    char a[32], b[32];
    if (!isfinite(start_s) || (stop_defined && !(isfinite(stop_s) && stop_s >= start_s))) {
        fmt_d(start_s, a);
        fmt_d(stop_s, b);
        if (!isfinite(start_s)) LOG_ERR(lg, "%s: startTime = %s must be finite", fn, a);
        else LOG_ERR(lg, "%s: stopTime = %s must be finite and >= startTime = %s", fn, b, a);
        return RK_ERROR;
    }
    x->tolerance_defined = tolerance_defined ? 1 : 0;
    x->tolerance = tolerance;
    x->start_time_s = x->time_s = start_s;
    x->stop_defined = stop_defined ? 1 : 0;
    x->stop_time_s = stop_defined ? stop_s : 0.0;
    return RK_OK;
}

int rk_check_step(const RkExperiment *x, const RkLogger *lg, const char *fn, const char *setup_fn, double t,
                  double h) {
    char a[32], b[32], d[32], e[32];
    double tol, end;
    /* the messages' numbers are formatted only when a check fails: formatting costs more than a step */
    if (!(isfinite(h) && h > 0.0)) {
        fmt_d(h, a);
        LOG_ERR(lg, "%s: communicationStepSize = %s must be finite and > 0", fn, a);
        return RK_ERROR;
    }
    tol = rk_time_tolerance(x->time_s);
    if (!isfinite(t) || fabs(t - x->time_s) > tol) {
        fmt_d(t, a);
        fmt_d(x->time_s, b);
        fmt_d(tol, d);
        fmt_d(t - x->time_s, e);
        LOG_ERR(lg, "%s: currentCommunicationPoint = %s differs from the FMU's time %s by %s, more than the "
                "tolerance %s s (1e-9 * max(1, |time|))", fn, a, b, e, d);
        return RK_ERROR;
    }
    end = t + h;
    if (x->stop_defined && end > x->stop_time_s + rk_time_tolerance(x->stop_time_s)) {
        fmt_d(end, a);
        fmt_d(x->stop_time_s, b);
        fmt_d(rk_time_tolerance(x->stop_time_s), d);
        LOG_ERR(lg, "%s: the step would end at %s, past stopTime = %s (%s) by more than the tolerance %s s "
                "(1e-9 * max(1, |stopTime|))", fn, a, b, setup_fn, d);
        return RK_ERROR;
    }
    return RK_OK;
}

/* ---- the resources folder ---- */
char *rk_resource_path(const RkLogger *lg, const char *fn, const char *resource_path) {
    char *path;
    size_t n;
    if (!resource_path || !*resource_path) {
        LOG_ERR(lg, "%s: resourcePath is %s; it must be the unpacked FMU's resources folder (a file-system path)",
                fn, resource_path ? "empty" : "NULL");
        return NULL;
    }
    if (strncmp(resource_path, "file:", 5) == 0) {
        LOG_ERR(lg, "%s: resourcePath '%s' is a URI; FMI 3.0 passes a plain path of the resources folder", fn,
                resource_path);
        return NULL;
    }
    n = strlen(resource_path);
    path = (char *)malloc(n + 1);
    if (!path) {
        LOG_ERR(lg, "%s: out of memory", fn);
        return NULL;
    }
    memcpy(path, resource_path, n + 1);
    while (n > 1 && (path[n - 1] == '/' || path[n - 1] == '\\')) path[--n] = '\0';
    return path;
}

int rk_check_resources(const RkLogger *lg, const char *fn, const char *path, const char *arg_name,
                       const char *shown, const char *token_name, const char *token) {
    RkRes *res;
    const char *v;
    int s = RK_ERROR;
    if (!rk_is_dir(path)) {
        LOG_ERR(lg, "%s: %s '%s': the folder '%s' does not exist or is not a folder", fn, arg_name, shown, path);
        return RK_ERROR;
    }
    res = rk_res_load(path, lg);
    if (!res) {
        LOG_ERR(lg, "%s: cannot read the resources of '%s'", fn, shown);
        return RK_ERROR;
    }
    v = rk_res_get(res, "guid");
    if (!v || strcmp(v, token) != 0)
        LOG_ERR(lg, "%s: %s '%s' differs from this FMU's guid '%s' (%s/%s): the modelDescription.xml and the "
                "resources come from different builds", fn, token_name, token, v ? v : "(missing)", path,
                RK_RESOURCES_FILE);
    else if (!(v = rk_res_get(res, "interface")) || strcmp(v, model_interface) != 0)
        LOG_ERR(lg, "%s: %s/%s: interface '%s' differs from the binary's '%s': resources written for another "
                "build", fn, path, RK_RESOURCES_FILE, v ? v : "(missing)", model_interface);
    else
        s = RK_OK;
    rk_res_free(res);
    return s;
}

/* ---- getters and setters ---- */
int rk_get_values(void *m, const unsigned *vr, size_t n, void *values, RkValues kind, rk_get_real_fn get_real) {
    size_t i;
    int worst = RK_OK, s = RK_OK, v;
    if (!get_real) get_real = model_get_real;
    for (i = 0; i < n; i++) {
        switch (kind) {
        case RK_V_DOUBLE: s = get_real(m, vr[i], (double *)values + i); break;
        case RK_V_INT: s = model_get_integer(m, vr[i], (int *)values + i); break;
        case RK_V_BOOL: s = model_get_boolean(m, vr[i], (int *)values + i); break;
        case RK_V_BOOL8:
            v = 0;
            s = model_get_boolean(m, vr[i], &v);
            ((_Bool *)values)[i] = v ? 1 : 0;
            break;
        case RK_V_STRING:
            ((const char **)values)[i] = NULL;
            s = model_get_string(m, vr[i], (const char **)values + i);
            break;
        }
        if (s > worst) worst = s;
        if (s >= RK_ERROR) break;
    }
    return worst;
}

int rk_set_values(const RkLogger *lg, const char *fn, void *m, const unsigned *vr, size_t n, const void *values,
                  RkValues kind, int initialized, rk_set_real_fn set_real) {
    size_t i;
    int worst = RK_OK, s = RK_OK;
    if (!set_real) set_real = model_set_real;
    for (i = 0; i < n; i++) {
        switch (kind) {
        case RK_V_DOUBLE: s = set_real(m, vr[i], ((const double *)values)[i], initialized); break;
        case RK_V_INT: s = model_set_integer(m, vr[i], ((const int *)values)[i], initialized); break;
        case RK_V_BOOL: s = model_set_boolean(m, vr[i], ((const int *)values)[i] != 0, initialized); break;
        case RK_V_BOOL8: s = model_set_boolean(m, vr[i], ((const _Bool *)values)[i] ? 1 : 0, initialized); break;
        case RK_V_STRING: {
            const char *text = ((const char *const *)values)[i];
            if (!text) {
                LOG_ERR(lg, "%s: value[%lu] (valueReference %u) is NULL", fn, (unsigned long)i, vr[i]);
                return RK_ERROR;
            }
            s = model_set_string(m, vr[i], text, initialized);
            break;
        }
        }
        if (s > worst) worst = s;
        if (s >= RK_ERROR) break;
    }
    return worst;
}

/* ---- FMU states ---- */
static void *mem_alloc(const RkMem *mem, size_t n) {
    void *p = (mem && mem->alloc && mem->free) ? mem->alloc(mem->ctx, n) : calloc(1, n);
    if (p) memset(p, 0, n);
    return p;
}

static void mem_free(const RkMem *mem, void *p) {
    if (!p) return;
    if (mem && mem->alloc && mem->free) mem->free(mem->ctx, p);
    else free(p);
}

RkSnap *rk_snap_for(const RkLogger *lg, const RkMem *mem, const char *fn, const char *arg, void **slot,
                    size_t api_size, size_t model_size) {
    RkSnap *s = (RkSnap *)*slot;
    if (s) {
        if (s->magic != RK_SNAP_MAGIC) {
            LOG_ERR(lg, "%s: *%s is not NULL and not a state of this FMU", fn, arg);
            return NULL;
        }
        if (s->api_size == api_size && s->model_size == model_size) return s;
        s->magic = 0;
        mem_free(mem, s);
        *slot = NULL;
    }
    s = (RkSnap *)mem_alloc(mem, sizeof(RkSnap) + api_size + model_size);
    if (!s) {
        LOG_ERR(lg, "%s: out of memory for a state of %lu bytes", fn,
                (unsigned long)(sizeof(RkSnap) + api_size + model_size));
        return NULL;
    }
    s->magic = RK_SNAP_MAGIC;
    s->api_size = api_size;
    s->model_size = model_size;
    *slot = s;
    return s;
}

int rk_snap_check(const RkLogger *lg, const char *fn, const char *arg, const RkSnap *s, size_t api_size,
                  size_t model_size) {
    if (!s || s->magic != RK_SNAP_MAGIC) {
        LOG_ERR(lg, "%s: %s is %s", fn, arg, s ? "not a state of this FMU" : "NULL");
        return RK_ERROR;
    }
    if (s->api_size != api_size || s->model_size != model_size) {
        LOG_ERR(lg, "%s: the state holds %lu model bytes, this model has %lu", fn, (unsigned long)s->model_size,
                (unsigned long)model_size);
        return RK_ERROR;
    }
    return RK_OK;
}

int rk_snap_free(const RkLogger *lg, const RkMem *mem, const char *fn, const char *arg, void **slot) {
    RkSnap *s;
    if (!slot || !*slot) return RK_OK;
    s = (RkSnap *)*slot;
    if (s->magic != RK_SNAP_MAGIC) {
        LOG_ERR(lg, "%s: *%s is not a state of this FMU", fn, arg);
        return RK_ERROR;
    }
    s->magic = 0; /* a second free of the same pointer is then refused, not a crash */
    mem_free(mem, s);
    *slot = NULL;
    return RK_OK;
}

size_t rk_snap_serialized_size(const RkSnap *s) { return RK_SER_HEADER + (size_t)(s->api_size + s->model_size); }

/* model_interface in RK_SER_IFACE_LEN bytes, zero-padded (a sha256 in hex fills them exactly). */
static void iface_bytes(char out[RK_SER_IFACE_LEN]) {
    size_t n = strlen(model_interface);
    memset(out, 0, RK_SER_IFACE_LEN);
    memcpy(out, model_interface, n < RK_SER_IFACE_LEN ? n : RK_SER_IFACE_LEN);
}

int rk_snap_serialize(const RkLogger *lg, const char *fn, const char *size_fn, const RkSnap *s, unsigned char *p,
                      size_t size, const char magic[8], uint32_t version) {
    size_t need = rk_snap_serialized_size(s);
    uint64_t payload = s->api_size + s->model_size, sum;
    char iface[RK_SER_IFACE_LEN];
    if (size < need) {
        LOG_ERR(lg, "%s: size = %lu bytes, the state needs %lu (%s)", fn, (unsigned long)size, (unsigned long)need,
                size_fn);
        return RK_ERROR;
    }
    memset(p, 0, RK_SER_HEADER);
    memcpy(p, magic, 8);
    memcpy(p + 8, &version, 4);
    iface_bytes(iface);
    memcpy(p + 16, iface, RK_SER_IFACE_LEN);
    memcpy(p + RK_SER_HEADER, s->bytes, (size_t)payload);
    sum = rk_fnv1a64(p + RK_SER_HEADER, (size_t)payload);
    memcpy(p + 16 + RK_SER_IFACE_LEN, &payload, 8);
    memcpy(p + 24 + RK_SER_IFACE_LEN, &sum, 8);
    return RK_OK;
}

const unsigned char *rk_ser_payload(const RkLogger *lg, const char *fn, const unsigned char *p, size_t size,
                                    const char magic[8], uint32_t version, size_t api_size, size_t model_size) {
    uint32_t v;
    uint64_t payload, sum;
    char iface[RK_SER_IFACE_LEN];
    if (size < RK_SER_HEADER) {
        LOG_ERR(lg, "%s: %lu bytes, fewer than the %d of the header: not a (whole) state of this FMU", fn,
                (unsigned long)size, RK_SER_HEADER);
        return NULL;
    }
    if (memcmp(p, magic, 8) != 0) {
        LOG_ERR(lg, "%s: the bytes do not start with this FMU's state marker", fn);
        return NULL;
    }
    memcpy(&v, p + 8, 4);
    if (v != version) {
        LOG_ERR(lg, "%s: state format version %lu, this binary reads %lu", fn, (unsigned long)v,
                (unsigned long)version);
        return NULL;
    }
    iface_bytes(iface);
    if (memcmp(iface, p + 16, RK_SER_IFACE_LEN) != 0) {
        LOG_ERR(lg, "%s: a state of another build (interface '%.64s', this binary's '%s')", fn,
                (const char *)(p + 16), model_interface);
        return NULL;
    }
    memcpy(&payload, p + 16 + RK_SER_IFACE_LEN, 8);
    memcpy(&sum, p + 24 + RK_SER_IFACE_LEN, 8);
    if (payload != (uint64_t)(size - RK_SER_HEADER)) {
        LOG_ERR(lg, "%s: the header announces %lu bytes after it, the buffer holds %lu: truncated or padded", fn,
                (unsigned long)payload, (unsigned long)(size - RK_SER_HEADER));
        return NULL;
    }
    if (payload != (uint64_t)(api_size + model_size)) {
        LOG_ERR(lg, "%s: %lu bytes of state, this model's state has %lu", fn, (unsigned long)payload,
                (unsigned long)(api_size + model_size));
        return NULL;
    }
    if (rk_fnv1a64(p + RK_SER_HEADER, (size_t)payload) != sum) {
        LOG_ERR(lg, "%s: checksum mismatch: the state's bytes are corrupted", fn);
        return NULL;
    }
    return p + RK_SER_HEADER;
}
