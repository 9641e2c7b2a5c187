/*
 * The callbacks of one native FMU's model, called by the FMI API files (fmi2Functions.c,
 * fmi3Functions.c, over common.c).  The layout follows Reference-FMUs: one model source per FMU
 * (rocket_model.c, recovery_model.c) behind this interface, the FMI state machine, argument checks
 * and logging in the API file.  Plain C99, no global state: everything lives in the model's own
 * block, so several instances share a process.
 *
 * Statuses are the FMI 2.0 ones (fmi2OK ... fmi2Fatal) as plain ints.  A model never crashes on a
 * bad value: it logs one line naming the variable, the value and what is allowed, and returns
 * RK_ERROR (or RK_DISCARD where the FMI standard allows a retry).
 */
#ifndef RK_MODEL_H
#define RK_MODEL_H

#include <stddef.h>

#define RK_OK 0
#define RK_WARNING 1
#define RK_DISCARD 2
#define RK_ERROR 3
#define RK_FATAL 4

/* Variable types and causalities of the variable table (rk_vars.h, generated from
 * rocketfmu/fmu/native/variables.py, the single source of names, value references and start values). */
#define RK_REAL 'r'
#define RK_INTEGER 'i'
#define RK_BOOLEAN 'b'
#define RK_STRING 's'

/* The API file's logger: status as above, category "logStatusError", "logStatusWarning" or
 * "logEvents"; message already formatted. */
typedef void (*rk_log_fn)(void *ctx, int status, const char *category, const char *message);

typedef struct {
    rk_log_fn log;
    void *ctx;
} RkLogger;

/* printf-style helper every model uses (common.c defines it). */
void rk_logf(const RkLogger *lg, int status, const char *category, const char *fmt, ...);

/* The model's interface hash: the binary refuses resources written for another interface.  Each
 * model file defines MODEL_INTERFACE (a string from rk_vars.h). */
extern const char *const model_interface;

/* Instantiation.  resources: the unpacked FMU's resources folder as a file-system path (UTF-8, no
 * trailing separator).  Reads what it needs from there now (NULL and a logged message when a file
 * is missing, unreadable or malformed).  The parameters start at their start values. */
void *model_new(const char *resources, const RkLogger *lg);
void model_free(void *m);

/* fmi2Reset: back to the state after model_new (parameters at start values, not initialized). */
int model_reset(void *m);

/* fmi2SetupExperiment's start time (s, host time): model time = host time - start time. */
int model_setup(void *m, double start_time_s);

/* fmi2ExitInitializationMode: build the flight from the parameters (every problem logged, one
 * line each, RK_ERROR when any).  After it, fixed parameters are refused by model_set_*. */
int model_exit_init(void *m);

/* One communication step from host time t (= the FMU's current time, checked by the API file)
 * to t + h (h > 0, finite, checked).  RK_DISCARD/RK_ERROR with a logged message when the model
 * cannot (a bad input, a step-size underflow). */
int model_do_step(void *m, double t, double h);

/* Get/set by value reference.  initialized: 1 after model_exit_init succeeded.  A model refuses
 * an unknown value reference, a variable of another type, setting an output, setting a fixed
 * parameter after initialization, and a value outside what the variable allows (NaN included).
 * get_string's pointer stays valid until the next call on this instance. */
int model_get_real(void *m, unsigned vr, double *value);
int model_get_integer(void *m, unsigned vr, int *value);
int model_get_boolean(void *m, unsigned vr, int *value);
int model_get_string(void *m, unsigned vr, const char **value);
int model_set_real(void *m, unsigned vr, double value, int initialized);
int model_set_integer(void *m, unsigned vr, int value, int initialized);
int model_set_boolean(void *m, unsigned vr, int value, int initialized);
int model_set_string(void *m, unsigned vr, const char *value, int initialized);

/* The whole model state as plain bytes (no pointers): fmi2GetFMUstate copies it, serialization
 * writes it after a header of the API file's.  model_set_state refuses bytes of another size or
 * of other parameters (RK_ERROR, logged). */
size_t model_state_size(void *m);
int model_get_state(void *m, void *buffer);
int model_set_state(void *m, const void *buffer);

/* Added for fmi2GetBooleanStatus(fmi2Terminated): 1 when the model has reached its end and
 * further steps change nothing (the rocket: landed), else 0.  Every model defines it. */
int model_terminated(void *m);

/* Co-Simulation time events (FMI 3.0's fmi3UpdateDiscreteStates nextEventTime; early return):
 * the host time (s) of the next discrete change the model will make at a communication point, as
 * its state stands now, or NaN when none is pending.  Asked by the API file after initialization,
 * after each step and after inputs are set; it changes nothing.  A model with continuous states
 * may answer NaN: its kernel meets its own time events inside a step. */
double model_cs_next_event_time(void *m);

/* ---- Model Exchange (FMI 2.0 chapter 3; an FMI 3.0 API file calls the same functions) ----
 * The API file checks the state machine, NULL pointers and the array sizes (n_states,
 * n_indicators); a model checks values.  Times are host times, as model_do_step's.  Discrete
 * changes (a segment's mass jump, a phase, a parachute) happen only in model_me_event_update. */

/* Sizes, constant for a model kind (the model description's Derivatives and
 * numberOfEventIndicators): callable from instantiation on. */
size_t model_n_states(void *m);
size_t model_n_indicators(void *m);

/* After model_exit_init succeeded in a Model Exchange instance: inputs act at once from now on
 * (no communication step holds them), time is the host's fmi2SetTime. */
int model_me_begin(void *m);

int model_me_set_time(void *m, double t);
int model_me_get_states(void *m, double *x);
int model_me_set_states(void *m, const double *x);
int model_me_nominals(void *m, double *x);
int model_me_derivatives(void *m, double *dx);
int model_me_indicators(void *m, double *z);

/* fmi2EventInfo as plain ints; next_event_time in host time */
typedef struct {
    int new_discrete_states_needed, terminate_simulation, nominals_changed, values_changed, next_event_time_defined;
    double next_event_time;
} RkEventInfo;

/* fmi2NewDiscreteStates: the discrete changes at the current time and state, all of them (one call
 * settles the instant: new_discrete_states_needed stays 0). */
int model_me_event_update(void *m, RkEventInfo *info);

/* fmi2CompletedIntegratorStep: *enter_event_mode = 1 when a discrete change is due that no event
 * indicator announces (a step event), *terminate = 1 when the model has reached its end. */
int model_me_step_completed(void *m, int *enter_event_mode, int *terminate);

#endif
