/*
 * What the FMI 2.0 and FMI 3.0 API files (fmi2Functions.c, fmi3Functions.c) share because it does
 * not depend on the FMI version: the model.h logger (rk_logf), log categories, the argument checks
 * of an experiment and a communication step, the check of an unpacked FMU's resources folder
 * against the binary, the getter/setter loops over the model's variables, and FMU states (their
 * memory and their serialization behind one header).  Each API file keeps its own state machine,
 * its FMI types and its messages' function names.  build.py links this file into every native FMU.
 * Plain C99, no global state.
 */
#ifndef RK_COMMON_H
#define RK_COMMON_H

#include <stddef.h>
#include <stdint.h>

#include "model.h"

/* ---- logging ---- */

/* The model description's LogCategories, in this order: bit k of a category set is category k. */
#define RK_N_CATEGORIES 4
#define RK_CAT_ALL_BIT (1u << 3) /* logAll */
#define RK_CAT_EVERY ((1u << RK_N_CATEGORIES) - 1u)

/* 1 when a message reaches the host: errors and warnings always, the rest when their category (or
 * logAll) is in the set. */
int rk_log_wanted(unsigned categories, int status, const char *category);

/* fmiXSetDebugLogging's categories: *categories updated (on: the named ones, or every one when
 * n = 0; off: the named ones removed), or RK_ERROR with one logged line (names NULL with n > 0,
 * an unknown name). */
int rk_debug_logging(const RkLogger *lg, const char *fn, int on, size_t n, const char *const names[],
                     unsigned *categories);

/* A NULL array argument with n values to transfer: logged, RK_ERROR. */
int rk_null_arg(const RkLogger *lg, const char *fn, const char *arg, size_t n);

/* State names of a state machine whose states are the bits 1 << i (names[i], n of them). */
const char *rk_state_name(unsigned state, const char *const names[], int n);

/* A call in a state its mask does not hold: logged (the state, the allowed ones). */
void rk_log_refused_state(const RkLogger *lg, const char *fn, unsigned state, unsigned mask,
                          const char *const names[], int n);

/* ---- the experiment ---- */

/* What an API file keeps of the experiment and saves in an FMU state (times in host time, s). */
typedef struct {
    int32_t initialized, stop_defined, tolerance_defined, pad_;
    double time_s, start_time_s, stop_time_s, tolerance;
} RkExperiment; /* 48 bytes, no padding */

/* Two host times count as the same within this (s): 1e-9 relative, 1e-9 absolute below 1 s (a
 * host summing its steps drifts by far less; a real mismatch is a step or more). */
double rk_time_tolerance(double t);

/* The start and stop time (fmi2SetupExperiment, fmi3EnterInitializationMode): checked (start
 * finite, stop finite and >= start when defined; RK_ERROR with one logged line) and stored in *x
 * with the time at start.  The models take their own steps: the tolerance is kept, not used. */
int rk_experiment_setup(RkExperiment *x, const RkLogger *lg, const char *fn, int tolerance_defined,
                        double tolerance, double start_s, int stop_defined, double stop_s);

/* A communication step from t by h: h finite and > 0, t the FMU's time within rk_time_tolerance,
 * t + h not past the stop time (set by setup_fn).  RK_OK, or RK_ERROR with one logged line. */
int rk_check_step(const RkExperiment *x, const RkLogger *lg, const char *fn, const char *setup_fn, double t,
                  double h);

/* ---- the resources folder ---- */

/* FMI 3.0's resourcePath: a plain path of the folder, with or without a trailing separator (a
 * file: URI refused).  Returns it without the trailing separator (malloc'd) or NULL, logged. */
char *rk_resource_path(const RkLogger *lg, const char *fn, const char *resource_path);

/* The resources folder at path (no trailing separator) is a folder whose rocketfmu-native.txt has
 * guid == token and this binary's interface.  shown: how the host named the folder (its argument
 * arg_name) in the messages; token_name: the token's argument.  RK_OK, or RK_ERROR logged. */
int rk_check_resources(const RkLogger *lg, const char *fn, const char *path, const char *arg_name,
                       const char *shown, const char *token_name, const char *token);

/* ---- getters and setters: model_get_* / model_set_* over arrays ---- */

/* How the values array holds its elements */
typedef enum {
    RK_V_DOUBLE, /* double */
    RK_V_INT,    /* int (fmi2Integer, fmi3Int32) */
    RK_V_BOOL,   /* int, 0 or not (fmi2Boolean) */
    RK_V_BOOL8,  /* C99 bool (fmi3Boolean) */
    RK_V_STRING  /* const char * */
} RkValues;

/* A getter or setter of one Float64 value in place of model_get_real / model_set_real (the FMI 3.0
 * event indicators); called with the loop's m. */
typedef int (*rk_get_real_fn)(void *m, unsigned vr, double *value);
typedef int (*rk_set_real_fn)(void *m, unsigned vr, double value, int initialized);

/* values[i] = variable vr[i] for i < n; the worst status, stopping at the first RK_ERROR.  get_real:
 * NULL for model_get_real. */
int rk_get_values(void *m, const unsigned *vr, size_t n, void *values, RkValues kind, rk_get_real_fn get_real);

/* Sets variable vr[i] = values[i]; as rk_get_values.  A NULL string is refused (logged, fn's). */
int rk_set_values(const RkLogger *lg, const char *fn, void *m, const unsigned *vr, size_t n, const void *values,
                  RkValues kind, int initialized, rk_set_real_fn set_real);

/* ---- FMU states ----
 * In memory: an RkSnap, the API file's data then the model's bytes.  Serialized: a 96-byte header
 * (8 bytes magic, 4 format version, 4 zero, 64 interface hash, 8 payload byte count, 8 FNV-1a 64
 * checksum of the payload) and the payload (the same two blocks), in the writing machine's byte
 * order: a state is read back by the same binary. */
#define RK_SER_IFACE_LEN 64
#define RK_SER_HEADER (8 + 4 + 4 + RK_SER_IFACE_LEN + 8 + 8)

/* The memory of FMU states: the host's functions (FMI 2.0's callbacks) or, with a NULL RkMem or
 * NULL functions, calloc/free.  alloc returns zeroed memory. */
typedef struct {
    void *(*alloc)(void *ctx, size_t n);
    void (*free)(void *ctx, void *p);
    void *ctx;
} RkMem;

typedef struct {
    uint64_t magic; /* RK_SNAP_MAGIC while alive, 0 once freed */
    uint64_t api_size, model_size;
    unsigned char bytes[]; /* api_size bytes of the API file's data (a multiple of 8), model_size of the model's */
} RkSnap;

#define RK_SNAP_MAGIC 0x524b534e41503032ull /* "RKSNAP02" */

uint64_t rk_fnv1a64(const unsigned char *p, size_t n);

/* *slot reused when it holds a state of these sizes, else a new one (the old freed).  NULL, logged,
 * when *slot is not NULL and no state of this FMU, or out of memory.  arg: the slot's name. */
RkSnap *rk_snap_for(const RkLogger *lg, const RkMem *mem, const char *fn, const char *arg, void **slot,
                    size_t api_size, size_t model_size);

/* s is a live state of these sizes: RK_OK, or RK_ERROR logged (arg: its name). */
int rk_snap_check(const RkLogger *lg, const char *fn, const char *arg, const RkSnap *s, size_t api_size,
                  size_t model_size);

/* fmiXFreeFMUState: NULL or *slot NULL is nothing to do; a pointer that is no live state refused. */
int rk_snap_free(const RkLogger *lg, const RkMem *mem, const char *fn, const char *arg, void **slot);

size_t rk_snap_serialized_size(const RkSnap *s);

/* Writes s into p (size bytes; too few refused, naming size_fn). */
int rk_snap_serialize(const RkLogger *lg, const char *fn, const char *size_fn, const RkSnap *s, unsigned char *p,
                      size_t size, const char magic[8], uint32_t version);

/* Checks the header of size bytes at p (magic, version, this binary's interface, a payload of
 * exactly api_size + model_size bytes, the checksum): the payload (p + RK_SER_HEADER), or NULL with
 * one logged line. */
const unsigned char *rk_ser_payload(const RkLogger *lg, const char *fn, const unsigned char *p, size_t size,
                                    const char magic[8], uint32_t version, size_t api_size, size_t model_size);

#endif
