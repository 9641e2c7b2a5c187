/*
 * The native FMUs' resources file, resources/rocketfmu-native.txt: UTF-8 text, one key=value a
 * line (no spaces around '='; empty lines and lines starting with '#' skipped; a key at most once).
 * Doubles are the 16 hex digits of their IEEE-754 bits, big-endian (Python
 * struct.pack('>d', x).hex()): exact, and independent of the host's C locale (a host may have set
 * a decimal comma).  Shared by the API file and every model; plain C99, no global state.
 */
#ifndef RK_RESOURCES_H
#define RK_RESOURCES_H

#include <stddef.h>
#include <stdio.h>

#include "model.h"

#define RK_RESOURCES_FILE "rocketfmu-native.txt"

typedef struct RkRes RkRes;

/* Reads dir/rocketfmu-native.txt.  NULL and one logged line (naming the file, the line and what
 * is wrong) when it is missing, unreadable or malformed. lg may be NULL (nothing logged); if not,
 * it must outlive the RkRes (rk_res_get_double logs through it). */
RkRes *rk_res_load(const char *dir, const RkLogger *lg);
void rk_res_free(RkRes *res);

/* The value of key, NULL when absent (not logged: the caller knows whether it is optional). */
const char *rk_res_get(const RkRes *res, const char *key);

/* key's value as a hex double: RK_OK, or RK_ERROR and a logged line when absent or malformed. */
int rk_res_get_double(const RkRes *res, const char *key, double *out);

/* dir + "/" + name, malloc'd (free() it); NULL when out of memory. */
char *rk_path_join(const char *dir, const char *name);

/* fmi2Instantiate's fmuResourceLocation (a file: URI) as a path, malloc'd; NULL with the reason
 * in why[] (n chars) when it is not one.  Takes file:///abs, file:/abs, file://localhost/abs,
 * percent-escapes (%20, UTF-8 bytes as %C3%A9...), with or without a trailing slash (removed).
 * windows: also file:///C:/dir -> C:/dir and file://server/share -> //server/share (forward
 * slashes: fopen takes them); elsewhere a host other than localhost is refused. */
char *rk_uri_to_path(const char *uri, int windows, char *why, size_t n);

/* fopen / "is a readable directory" for a UTF-8 path (on Windows through the wide-character
 * calls, so non-ASCII folders work whatever the ANSI code page). */
FILE *rk_fopen(const char *path, const char *mode);
int rk_is_dir(const char *path);

/* x as Python's repr(float) writes it ("0.438", "-1.0", "1e-05", "nan", "inf"): the shortest
 * digits that read back as x, whatever the C locale's decimal point.  buf: at least 32 chars. */
void rk_format_double(double x, char *buf, size_t size);

#endif
