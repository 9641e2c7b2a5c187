/*
 * Helpers of the FMI 3.0 API file (fmi3Functions.c) that do not depend on an FMI version: the
 * model.h logger (rk_logf), the FMU-state serialization header, the time tolerance of a
 * communication point and the check of an unpacked FMU's resources folder against the binary.
 * fmi2Functions.c still has its own copies of these (it is linked without common.c); moving it
 * onto this file is a follow-up.  Plain C99, no global state.
 */
#ifndef RK_COMMON_H
#define RK_COMMON_H

#include <stddef.h>
#include <stdint.h>

#include "model.h"

/* The serialized state's header: 8 bytes magic, 4 format version, 4 zero, 64 interface hash,
 * 8 payload byte count, 8 FNV-1a 64 checksum of the payload. */
#define RK_SER_IFACE_LEN 64
#define RK_SER_HEADER (8 + 4 + 4 + RK_SER_IFACE_LEN + 8 + 8)

uint64_t rk_fnv1a64(const unsigned char *p, size_t n);

/* Writes the header for a payload already at p + RK_SER_HEADER (payload bytes long). */
void rk_ser_write_header(unsigned char *p, const char magic[8], uint32_t version, size_t payload);

/* Checks the header of size bytes at p: magic, version, this binary's interface, a payload of
 * exactly want_payload bytes, the checksum.  RK_OK, or RK_ERROR with one logged line (fn first). */
int rk_ser_check_header(const RkLogger *lg, const char *fn, const unsigned char *p, size_t size,
                        const char magic[8], uint32_t version, size_t want_payload);

/* Two host times count as the same within this (s): 1e-9 relative, 1e-9 absolute below 1 s. */
double rk_time_tolerance(double t);

/* The resources folder of an instantiation: a plain path (FMI 3.0) with or without a trailing
 * separator; checks that it is a folder whose rocketfmu-native.txt has guid == token and this
 * binary's interface.  Returns the path without the trailing separator (malloc'd) or NULL with
 * one logged line naming fn, the value and what is wrong. */
char *rk_check_resources(const RkLogger *lg, const char *fn, const char *resource_path, const char *token);

#endif
