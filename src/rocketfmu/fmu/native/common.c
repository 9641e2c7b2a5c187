/* See common.h. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "resources.h"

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

static void iface_bytes(char out[RK_SER_IFACE_LEN]) {
    size_t n = strlen(model_interface);
    memset(out, 0, RK_SER_IFACE_LEN);
    memcpy(out, model_interface, n < RK_SER_IFACE_LEN ? n : RK_SER_IFACE_LEN);
}

void rk_ser_write_header(unsigned char *p, const char magic[8], uint32_t version, size_t payload) {
    uint64_t n = (uint64_t)payload, sum = rk_fnv1a64(p + RK_SER_HEADER, payload);
    char iface[RK_SER_IFACE_LEN];
    memset(p, 0, RK_SER_HEADER);
    memcpy(p, magic, 8);
    memcpy(p + 8, &version, 4);
    iface_bytes(iface);
    memcpy(p + 16, iface, RK_SER_IFACE_LEN);
    memcpy(p + 16 + RK_SER_IFACE_LEN, &n, 8);
    memcpy(p + 24 + RK_SER_IFACE_LEN, &sum, 8);
}

int rk_ser_check_header(const RkLogger *lg, const char *fn, const unsigned char *p, size_t size,
                        const char magic[8], uint32_t version, size_t want_payload) {
    uint32_t v;
    uint64_t payload, sum;
    char iface[RK_SER_IFACE_LEN];
    if (size < RK_SER_HEADER) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: %lu bytes, fewer than the %d of the header: not a (whole) "
                "state of this FMU", fn, (unsigned long)size, RK_SER_HEADER);
        return RK_ERROR;
    }
    if (memcmp(p, magic, 8) != 0) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: the bytes do not start with this FMU's state marker", fn);
        return RK_ERROR;
    }
    memcpy(&v, p + 8, 4);
    if (v != version) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: state format version %lu, this binary reads %lu", fn,
                (unsigned long)v, (unsigned long)version);
        return RK_ERROR;
    }
    iface_bytes(iface);
    if (memcmp(iface, p + 16, RK_SER_IFACE_LEN) != 0) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: a state of another build (interface '%.64s', this binary's "
                "'%s')", fn, (const char *)(p + 16), model_interface);
        return RK_ERROR;
    }
    memcpy(&payload, p + 16 + RK_SER_IFACE_LEN, 8);
    memcpy(&sum, p + 24 + RK_SER_IFACE_LEN, 8);
    if (payload != (uint64_t)(size - RK_SER_HEADER)) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: the header announces %lu bytes after it, the buffer holds %lu: "
                "truncated or padded", fn, (unsigned long)payload, (unsigned long)(size - RK_SER_HEADER));
        return RK_ERROR;
    }
    if (payload != (uint64_t)want_payload) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: %lu bytes of state, this model's state has %lu", fn,
                (unsigned long)payload, (unsigned long)want_payload);
        return RK_ERROR;
    }
    if (rk_fnv1a64(p + RK_SER_HEADER, (size_t)payload) != sum) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: checksum mismatch: the state's bytes are corrupted", fn);
        return RK_ERROR;
    }
    return RK_OK;
}

double rk_time_tolerance(double t) { return 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0); }

char *rk_check_resources(const RkLogger *lg, const char *fn, const char *resource_path, const char *token) {
    char *path;
    size_t n;
    RkRes *res;
    const char *v;
    if (!resource_path || !*resource_path) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: resourcePath is %s; it must be the unpacked FMU's resources "
                "folder (a file-system path)", fn, resource_path ? "empty" : "NULL");
        return NULL;
    }
    if (strncmp(resource_path, "file:", 5) == 0) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: resourcePath '%s' is a URI; FMI 3.0 passes a plain path of the "
                "resources folder", fn, resource_path);
        return NULL;
    }
    n = strlen(resource_path);
    path = (char *)malloc(n + 1);
    if (!path) return NULL;
    memcpy(path, resource_path, n + 1);
    while (n > 1 && (path[n - 1] == '/' || path[n - 1] == '\\')) path[--n] = '\0';
    if (!rk_is_dir(path)) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: resourcePath '%s' does not exist or is not a folder", fn,
                resource_path);
        free(path);
        return NULL;
    }
    res = rk_res_load(path, lg);
    if (!res) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: cannot read the resources of '%s'", fn, resource_path);
        free(path);
        return NULL;
    }
    v = rk_res_get(res, "guid");
    if (!v || strcmp(v, token) != 0) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: instantiationToken '%s' differs from this FMU's '%s' (%s/%s): "
                "the modelDescription.xml and the resources come from different builds", fn, token,
                v ? v : "(missing)", path, RK_RESOURCES_FILE);
        rk_res_free(res);
        free(path);
        return NULL;
    }
    v = rk_res_get(res, "interface");
    if (!v || strcmp(v, model_interface) != 0) {
        rk_logf(lg, RK_ERROR, "logStatusError", "%s: %s/%s: interface '%s' differs from the binary's '%s': resources "
                "written for another build", fn, path, RK_RESOURCES_FILE, v ? v : "(missing)", model_interface);
        rk_res_free(res);
        free(path);
        return NULL;
    }
    rk_res_free(res);
    return path;
}
