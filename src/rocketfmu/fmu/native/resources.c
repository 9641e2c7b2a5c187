/* The resources file reader and small path helpers (see resources.h). */
#include "resources.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#ifdef _WIN32
#include <windows.h>
#include <wchar.h>
#endif

/* A resources file is a few hundred bytes; anything this big is not one. */
#define RK_RES_MAX_BYTES (1L << 20)

typedef struct {
    char *key;
    char *value;
} RkPair;

struct RkRes {
    char *text; /* the file, its '\n' and '=' replaced by NULs: the pairs point into it */
    RkPair *pairs;
    size_t n;
    char *path; /* for messages */
    const RkLogger *lg;
};

#define LOG_ERROR(lg, ...) do { if (lg) rk_logf((lg), RK_ERROR, "logStatusError", __VA_ARGS__); } while (0)

char *rk_path_join(const char *dir, const char *name) {
    size_t a = strlen(dir), b = strlen(name);
    char *out = (char *)malloc(a + b + 2);
    if (!out) return NULL;
    memcpy(out, dir, a);
    out[a] = '/'; /* forward slashes work on Windows too */
    memcpy(out + a + 1, name, b + 1);
    return out;
}

#ifdef _WIN32
static wchar_t *widen(const char *s) {
    int n = MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, s, -1, NULL, 0);
    wchar_t *w;
    if (n <= 0) return NULL;
    w = (wchar_t *)malloc(sizeof(wchar_t) * (size_t)n);
    if (w && MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, s, -1, w, n) != n) {
        free(w);
        w = NULL;
    }
    return w;
}
#endif

FILE *rk_fopen(const char *path, const char *mode) {
#ifdef _WIN32
    wchar_t *wp = widen(path), *wm = widen(mode);
    FILE *f = (wp && wm) ? _wfopen(wp, wm) : NULL;
    free(wp);
    free(wm);
    return f;
#else
    return fopen(path, mode);
#endif
}

int rk_is_dir(const char *path) {
#ifdef _WIN32
    struct _stat st;
    wchar_t *wp = widen(path);
    int ok = wp && _wstat(wp, &st) == 0 && (st.st_mode & _S_IFDIR);
    free(wp);
    return ok;
#else
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
#endif
}

static int hexval(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

static int parse_hex_double(const char *s, double *out) {
    uint64_t bits = 0;
    int i;
    for (i = 0; i < 16; i++) {
        int v = hexval(s[i]);
        if (v < 0) return 0;
        bits = (bits << 4) | (uint64_t)v;
    }
    if (s[16] != '\0') return 0;
    memcpy(out, &bits, sizeof bits); /* IEEE-754 doubles in every target's byte order */
    return 1;
}

void rk_res_free(RkRes *res) {
    if (!res) return;
    free(res->text);
    free(res->pairs);
    free(res->path);
    free(res);
}

RkRes *rk_res_load(const char *dir, const RkLogger *lg) {
    RkRes *res = NULL;
    FILE *f = NULL;
    long size;
    size_t nlines = 1, i, line_no = 0;
    char *p, *end;
    if (!dir) {
        LOG_ERROR(lg, "resources: no resources folder given");
        return NULL;
    }
    res = (RkRes *)calloc(1, sizeof *res);
    if (!res || !(res->path = rk_path_join(dir, RK_RESOURCES_FILE))) goto oom;
    res->lg = lg;
    f = rk_fopen(res->path, "rb");
    if (!f) {
        LOG_ERROR(lg, "%s: cannot be opened (missing or unreadable); the FMU's resources are incomplete",
                  res->path);
        goto fail;
    }
    if (fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        LOG_ERROR(lg, "%s: cannot be read", res->path);
        goto fail;
    }
    if (size > RK_RES_MAX_BYTES) {
        LOG_ERROR(lg, "%s: %ld bytes, more than the %ld a resources file may have", res->path, size,
                  RK_RES_MAX_BYTES);
        goto fail;
    }
    if (!(res->text = (char *)malloc((size_t)size + 1))) goto oom;
    if (fread(res->text, 1, (size_t)size, f) != (size_t)size) {
        LOG_ERROR(lg, "%s: cannot be read", res->path);
        goto fail;
    }
    fclose(f);
    f = NULL;
    res->text[size] = '\0';
    if (strlen(res->text) != (size_t)size) {
        LOG_ERROR(lg, "%s: contains a NUL byte; it must be UTF-8 text", res->path);
        goto fail;
    }
    for (p = res->text; *p; p++) nlines += (*p == '\n');
    if (!(res->pairs = (RkPair *)calloc(nlines, sizeof(RkPair)))) goto oom;
    p = res->text;
    if ((unsigned char)p[0] == 0xEF && (unsigned char)p[1] == 0xBB && (unsigned char)p[2] == 0xBF) p += 3;
    for (;;) {
        char *eq;
        line_no++;
        end = strchr(p, '\n');
        if (end) *end = '\0';
        if (end > p && end[-1] == '\r') end[-1] = '\0';
        else if (!end && *p && p[strlen(p) - 1] == '\r') p[strlen(p) - 1] = '\0';
        if (*p && *p != '#') {
            eq = strchr(p, '=');
            if (!eq || eq == p) {
                LOG_ERROR(lg, "%s, line %lu: '%s' is not key=value", res->path, (unsigned long)line_no, p);
                goto fail;
            }
            *eq = '\0';
            for (i = 0; i < res->n; i++) {
                if (strcmp(res->pairs[i].key, p) == 0) {
                    LOG_ERROR(lg, "%s, line %lu: key '%s' given twice", res->path, (unsigned long)line_no, p);
                    goto fail;
                }
            }
            res->pairs[res->n].key = p;
            res->pairs[res->n].value = eq + 1;
            res->n++;
        }
        if (!end) break;
        p = end + 1;
    }
    return res;
oom:
    LOG_ERROR(lg, "resources: out of memory reading %s/%s", dir, RK_RESOURCES_FILE);
fail:
    if (f) fclose(f);
    rk_res_free(res);
    return NULL;
}

const char *rk_res_get(const RkRes *res, const char *key) {
    size_t i;
    if (!res || !key) return NULL;
    for (i = 0; i < res->n; i++)
        if (strcmp(res->pairs[i].key, key) == 0) return res->pairs[i].value;
    return NULL;
}

int rk_res_get_double(const RkRes *res, const char *key, double *out) {
    const char *v = rk_res_get(res, key);
    if (!res || !out) return RK_ERROR;
    if (!v) {
        LOG_ERROR(res->lg, "%s: key '%s' is missing", res->path, key);
        return RK_ERROR;
    }
    if (!parse_hex_double(v, out)) {
        LOG_ERROR(res->lg, "%s: %s=%s is not a double as 16 hex digits of its IEEE-754 bits", res->path, key, v);
        return RK_ERROR;
    }
    return RK_OK;
}

void rk_format_double(double x, char *buf, size_t size) {
    char tmp[64], digits[24];
    int prec, nd = 0, exp10 = 0, decpt, neg, i;
    char *q, *o = tmp;
    if (size == 0) return;
    if (isnan(x)) {
        snprintf(buf, size, "nan");
        return;
    }
    if (isinf(x)) {
        snprintf(buf, size, x > 0 ? "inf" : "-inf");
        return;
    }
    neg = signbit(x) != 0;
    if (x == 0.0) {
        snprintf(buf, size, neg ? "-0.0" : "0.0");
        return;
    }
    /* The shortest %.*e that reads back as x (strtod reads the locale's decimal point, as
     * snprintf writes it). */
    for (prec = 0; prec < 17; prec++) {
        snprintf(tmp, sizeof tmp, "%.*e", prec, x);
        if (strtod(tmp, NULL) == x) break;
    }
    /* Its digits (whatever the decimal separator) and exponent. */
    for (q = tmp; *q && *q != 'e' && *q != 'E'; q++)
        if (*q >= '0' && *q <= '9' && nd < (int)sizeof digits - 1) digits[nd++] = *q;
    if (*q) exp10 = atoi(q + 1);
    while (nd > 1 && digits[nd - 1] == '0') nd--;
    digits[nd] = '\0';
    decpt = exp10 + 1; /* x = 0.d1d2... * 10^decpt */
    if (neg) *o++ = '-';
    if (decpt <= -4 || decpt > 16) { /* Python's repr switches to exponent notation here */
        *o++ = digits[0];
        if (nd > 1) {
            *o++ = '.';
            for (i = 1; i < nd; i++) *o++ = digits[i];
        }
        snprintf(o, sizeof tmp - (size_t)(o - tmp), "e%c%02d", exp10 < 0 ? '-' : '+', exp10 < 0 ? -exp10 : exp10);
    } else if (decpt <= 0) {
        *o++ = '0';
        *o++ = '.';
        for (i = 0; i < -decpt; i++) *o++ = '0';
        for (i = 0; i < nd; i++) *o++ = digits[i];
        *o = '\0';
    } else {
        for (i = 0; i < decpt; i++) *o++ = i < nd ? digits[i] : '0';
        *o++ = '.';
        if (nd > decpt)
            for (i = decpt; i < nd; i++) *o++ = digits[i];
        else
            *o++ = '0';
        *o = '\0';
    }
    snprintf(buf, size, "%s", tmp);
}

static int ieq_prefix(const char *s, const char *prefix) {
    for (; *prefix; s++, prefix++) {
        char a = *s, b = *prefix;
        if (a >= 'A' && a <= 'Z') a = (char)(a - 'A' + 'a');
        if (a != b) return 0;
    }
    return 1;
}

char *rk_uri_to_path(const char *uri, int windows, char *why, size_t n) {
    const char *rest, *path, *src;
    char *out, *o;
    size_t host_len = 0, len;
    const char *host = NULL;
    if (why && n) why[0] = '\0';
    if (!uri || !*uri) {
        snprintf(why, n, "no resource location given (NULL or empty)");
        return NULL;
    }
    if (!ieq_prefix(uri, "file:")) {
        snprintf(why, n, "'%s' is not a file: URI", uri);
        return NULL;
    }
    rest = uri + 5;
    if (rest[0] == '/' && rest[1] == '/') {
        host = rest + 2;
        path = strchr(host, '/');
        if (!path) path = host + strlen(host);
        host_len = (size_t)(path - host);
        if (host_len == 9 && ieq_prefix(host, "localhost")) host_len = 0;
        if (host_len && !windows) {
            snprintf(why, n, "'%s' names the host '%.*s': only local files (file:///..., file://localhost/...) "
                     "are supported", uri, (int)host_len, host);
            return NULL;
        }
    } else {
        path = rest;
    }
    if (path[0] != '/') {
        snprintf(why, n, "'%s' is not an absolute file: URI (file:///path or file:/path)", uri);
        return NULL;
    }
    if (strpbrk(path, "?#")) {
        snprintf(why, n, "'%s' has a query or fragment ('?' or '#' must be written %%3F, %%23)", uri);
        return NULL;
    }
    len = strlen(path);
    out = (char *)malloc(len + host_len + 3);
    if (!out) {
        snprintf(why, n, "out of memory");
        return NULL;
    }
    o = out;
    if (host_len) { /* Windows UNC: //server/share */
        *o++ = '/';
        *o++ = '/';
        memcpy(o, host, host_len);
        o += host_len;
    }
    for (src = path; *src; src++) {
        if (*src == '%') {
            int hi = hexval(src[1]), lo = hi < 0 ? -1 : hexval(src[2]);
            if (hi < 0 || lo < 0) {
                snprintf(why, n, "'%s' has a malformed percent-escape at '%.3s'", uri, src);
                free(out);
                return NULL;
            }
            if (hi == 0 && lo == 0) {
                snprintf(why, n, "'%s' holds %%00 (a NUL byte)", uri);
                free(out);
                return NULL;
            }
            *o++ = (char)(hi * 16 + lo);
            src += 2;
        } else {
            *o++ = *src;
        }
    }
    *o = '\0';
    /* /C:/dir or /C|/dir (a drive letter) -> C:/dir */
    if (windows && !host_len && ((out[1] >= 'A' && out[1] <= 'Z') || (out[1] >= 'a' && out[1] <= 'z'))
        && (out[2] == ':' || out[2] == '|') && (out[3] == '/' || out[3] == '\0')) {
        memmove(out, out + 1, strlen(out));
        out[1] = ':';
    }
    /* Drop trailing slashes, keeping a root ("/", "C:/") */
    len = strlen(out);
    while (len > 1 && out[len - 1] == '/' && !(len == 3 && out[1] == ':')) out[--len] = '\0';
    if (windows && len == 2 && out[1] == ':') { out[2] = '/'; out[3] = '\0'; }
    return out;
}
