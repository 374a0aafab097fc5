/*
 * instance.h - one FMU instance: its FMI state, the value buffers, the Python side, logging.
 *
 * Real, Integer and Boolean values live in C arrays here, so fmi2Get/Set of these types never
 * enter Python. The slave sees its variables as plain attributes: before each call into Python
 * the values the host changed are written into the slave's __dict__ (push_values), afterwards they
 * are read back (pull_values): after fmi2DoStep only those a step may change (outputs, locals,
 * calculated parameters; the runtime's step_written table), after any other call all of them
 * (setup, reset and state restore may change parameters too). fmi2DoStep is thus one Python call
 * plus a few dictionary operations. What the host sets in Instantiated and InitializationMode is
 * also recorded (mark_host_set) and passed on at the next push, for the slave's set_by_host().
 *
 * Value references are numbered Reals first, then Integers, Booleans, Strings (the runtime's
 * order), so a value reference minus the count of the types before it indexes its type's buffer.
 * Strings stay in the slave's __dict__.
 *
 * An FMI Enumeration is an Integer here: its buffer holds the item's value (1..N, fmi2SetInteger
 * refuses any other), while the slave's __dict__ holds the item's name; push_values and pull_values
 * translate through the runtime's tables (enum_items, enum_values).
 *
 * Functions marked "With the GIL" expect the caller to hold it, the others take it as needed.
 */
#ifndef PYFMU_INSTANCE_H
#define PYFMU_INSTANCE_H

#include "pyfmu_internal.h"

/* FMI 2.0 co-simulation states and Model Exchange's two modes, one bit each so that a set of them is a mask
 * (runtime.py's _WRAPPER_STATES lists those an FMU state may hold). */
enum {
    S_INSTANTIATED = 1 << 0,
    S_INITIALIZATION = 1 << 1,
    S_STEP_COMPLETE = 1 << 2,
    S_STEP_FAILED = 1 << 3,
    S_TERMINATED = 1 << 4,
    S_ERROR = 1 << 5,
    S_FATAL = 1 << 6,
    S_EVENT_MODE = 1 << 7,
    S_CONTINUOUS_TIME = 1 << 8
};

/* tells an instance from a stray pointer a host passes */
#define PYFMU_MAGIC 0x50794d55u
#define CATEGORY_COUNT 5
#define ALL_CATEGORIES ((1u << CATEGORY_COUNT) - 1)

typedef struct {
    unsigned magic;
    char *name;
    fmi2CallbackFunctions callbacks;
    int logging_on;
    unsigned categories;
    int state;
    double start_time, time, last_successful_time;
    int terminate_requested;
    int dirty; /* inputs/parameters changed in initialisation mode since setup() last ran */
    PyObject *runtime, *step, *setup;
    PyObject *namespace; /* the slave's __dict__ */
    PyObject **keys;     /* attribute name per value reference */
    double *reals;
    int *integers, *booleans;
    size_t n_reals, n_integers, n_booleans, n_strings;
    fmi2ValueReference *changed; /* value references the host set since the last push */
    size_t n_changed;
    unsigned char *is_changed;
    /* value references (any type) the host set in Instantiated or InitializationMode since the last
     * push: the runtime records them for the slave's set_by_host() */
    fmi2ValueReference *host_set;
    size_t n_host_set;
    unsigned char *is_host_set;
    /* per Integer buffer index, for an Enumeration: its item count (0: a plain Integer), the item names
     * in value order (a tuple), item name -> value (a dict), and its text for messages
     * ("Controller (1 = adrc, 2 = cc1, 3 = cc2)") */
    int *enum_count;
    PyObject **enum_items, **enum_values;
    char **enum_text;
    unsigned char *settable; /* per value reference */
    fmi2ValueReference *step_pull; /* Real/Integer/Boolean value references a step may change */
    size_t n_step_pull;
    unsigned char *step_written;   /* per value reference: 1 when in step_pull */
    char **string_cache;     /* last fmi2GetString results, owned here */
    char **names;            /* per value reference, for messages; one block */
    size_t n_names;
    int can_get_and_set_state;
    int interrupted; /* a KeyboardInterrupt ended a call into Python: give it back (deliver_interrupt) */
    /* Model Exchange (continuous.h): instantiated for it; the Real value references of the continuous states and
     * of their derivatives, in state order; what the slave's derivatives() may change (step_pull without the
     * states); whether the buffers hold what derivatives() gives for the states, inputs and time the host set */
    int model_exchange;
    size_t n_states;
    fmi2ValueReference *state_vr, *derivative_vr, *evaluate_pull;
    size_t n_evaluate_pull;
    int evaluated;
    PyObject *derivatives; /* runtime.derivatives */
    /* FMI 3.0 (fmi3_functions.c): the host's logger, which log_message prefers to the FMI 2.0 one; whether the host
     * uses event mode; the slave's input clock (has_clock, its value reference after every variable, its name), its
     * interval once initialisation ended, whether the host activated it in this event mode, whether the host
     * has read an interval since it was last set (fmi3GetIntervalDecimal's qualifier), when the next tick is due
     * (infinite: unknown, after a restored state) and whether a missed tick was reported */
    int fmi_version; /* 3 for an FMI 3.0 instance (its states' names), else 0 */
    fmi3LogMessageCallback log_message3;
    fmi3InstanceEnvironment environment3;
    int event_mode_used;
    int has_clock, clock_active, interval_read;
    fmi2ValueReference clock_vr;
    double clock_interval, next_tick;
    int tick_missed;
    char clock_name[128];
} Instance;

/* ---- logging */

/* Warnings, discards, errors and fatals always reach the logger; info only when enabled. */
void log_message(const Instance *inst, fmi2Status status, const char *category, const char *format, ...)
    __attribute__((format(printf, 4, 5)));
#define LOG_ERROR(inst, ...) log_message((inst), fmi2Error, "logStatusError", __VA_ARGS__)
/* the bit of a log category name in Instance.categories, 0 if unknown */
unsigned category_bit(const char *category);
/* The body of fmi2SetDebugLogging/fmi3SetDebugLogging (function) after the state check: categories[0..n) all
 * known, or none (n = 0) for all of them. */
fmi2Status set_debug_logging(Instance *inst, const char *function, int logging_on, size_t n,
                             const char *const categories[]);
const char *state_name(int state);
/* The name of state as the instance's FMI version calls it (FMI 3.0: StepMode, StepDiscarded). */
const char *instance_state_name(const Instance *inst, int state);
const char *variable_name(const Instance *inst, fmi2ValueReference vr);
/* Record the outcome of a call into Python: errors move to Error, fatals to Fatal; then deliver_interrupt. */
fmi2Status settle(Instance *inst, fmi2Status status);
/* At the end of an FMI call: if a KeyboardInterrupt ended a call into Python, raise it again for the
 * host (PyErr_SetInterrupt: a Python host's main thread gets it right after the call returns). */
void deliver_interrupt(Instance *inst);

/* ---- creation and release */

/* An instance in state Instantiated without a Python side yet; NULL when out of memory. */
Instance *new_instance(const char *name, const fmi2CallbackFunctions *callbacks, int logging_on);
/* Load the slave from resources/python and attach its runtime; 0, or -1 after logging why. */
int attach_slave(Instance *inst, const char *resources);
/* The instantiation's checks and loading, for the entry point function: the record in resources, the host's token
 * (FMI 2.0's GUID, FMI 3.0's instantiationToken: token_name) against it, a usable Python, the slave attached; 0, or
 * -1 after logging why. */
int load_fmu(Instance *inst, const char *function, const char *resources, const char *token, const char *token_name);
/* pointer as an instance in one of allowed_states (the entry of every FMI function taking one), else NULL after
 * logging why: on stderr for a pointer that is no instance, which has no logger. */
Instance *entered_instance(void *pointer, const char *function, int allowed_states);
/* Drop the Python side (calling the slave's terminate first unless Fatal) and free the instance. */
void free_instance(Instance *inst);

/* ---- calls into the runtime, with the host's values pushed before and the slave's pulled after */

/* runtime.<method>(*arguments); steals the arguments tuple (NULL means "building it failed").
 * checking: see pull_values. With the GIL. */
fmi2Status call_runtime(Instance *inst, const char *method, PyObject *arguments, const char *checking);
/* For runtime methods returning (messages, value): runtime.<method>(*arguments), stealing the arguments
 * tuple (NULL means "building it failed"); *value gets a new reference or NULL. With the GIL. */
fmi2Status call_runtime_value(Instance *inst, const char *method, PyObject *arguments, PyObject **value);
/* Turn a runtime result (None or a list of (status, category, message)) into a status, logging it;
 * NULL means the call raised. Steals the reference. With the GIL. */
fmi2Status consume_messages(Instance *inst, PyObject *result, const char *what);
/* Log the pending Python exception and clear it: with its traceback, or as one line when it has a true
 * attribute pyfmu_brief (the bootstrap's "the slave needs the module ..."); a KeyboardInterrupt is
 * "interrupted", fmi2Error, and marks the instance for deliver_interrupt. Returns the status logged
 * (status, or fmi2Error for an interrupt). With the GIL. */
fmi2Status log_python_exception(Instance *inst, fmi2Status status, const char *what);
/* Run setup() if anything changed since it last ran (initialisation mode only). */
fmi2Status refresh_initial_values(Instance *inst);
/* The slave's step from t over h. */
fmi2Status step_slave(Instance *inst, double t, double h);
/* Model Exchange: the slave's derivatives() at the instance's time, reading back evaluate_pull. */
fmi2Status evaluate_slave(Instance *inst);
/* A fresh slave object (runtime.reset), forgetting what the host set. */
fmi2Status reset_slave(Instance *inst);

/* ---- the bodies of the life-cycle entry points after their state check, shared by FMI 2.0 and 3.0 (function names
 * the entry point in messages) */

/* The experiment's start (and the time), a stop time not before it; fmi2Error for a start that is not finite. */
fmi2Status set_experiment(Instance *inst, const char *function, double start_time, int stop_time_defined,
                          double stop_time);
/* The slave's teardown, then Terminated. */
fmi2Status terminate_instance(Instance *inst, const char *function);
/* A fresh slave (reset_slave), then Instantiated with the times and flags of a new instance. */
fmi2Status reset_instance(Instance *inst);
/* One communication step from t over h after checking both: advance (step_slave, or what a clocked FMI 3.0 slave
 * does instead) runs it; then the times move on, or a refused step (fmi2Discard) moves to StepFailed and asks the
 * host to terminate. */
fmi2Status do_step(Instance *inst, const char *function, double t, double h,
                   fmi2Status (*advance)(Instance *inst, double t, double h));
/* Read every Real, Integer and Boolean variable back. With the GIL.
 * checking (the FMI function's name, or NULL): the call ends a stretch of steps, so a parameter or
 * input whose value differs from the host's was assigned by step(), which FMI forbids and the
 * host did not see; say so with a warning. */
fmi2Status pull_values(Instance *inst, const char *checking);

/* ---- the host's values */

/* Remember that the host set vr, for the next push_values. */
void mark_changed(Instance *inst, fmi2ValueReference vr);
/* Remember, before the end of initialisation, that the host set vr (for the slave's set_by_host()). */
void mark_host_set(Instance *inst, fmi2ValueReference vr);
/* Log that the slave's variable vr holds value (NULL: was deleted), not what its type needs. With the GIL. */
fmi2Status bad_value(Instance *inst, fmi2ValueReference vr, PyObject *value, const char *expected);

#endif
