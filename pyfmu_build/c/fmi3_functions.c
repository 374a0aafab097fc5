/*
 * fmi3_functions.c - the FMI 3.0 common and co-simulation entry points, exported with fmi3_model_exchange.c's
 * Model Exchange ones and fmi3_other_interfaces.c's refusal of Scheduled Execution.
 *
 * Laid out like fmi2_functions.c (and the Modelica Reference-FMUs' src/fmi3Functions.c): one table of the
 * states each function allows and one checked entry (ENTER3) at the start of every function taking an
 * instance. The work is done by the version-independent files: values.c (Get/Set), fmu_state.c (FMU states),
 * instance.c (the instance, the calls into Python, logging).
 *
 * The co-simulation state machine of FMI 3.0 (section 4.2): fmi3ExitInitializationMode enters Event Mode when
 * the host instantiated with eventModeUsed, else Step Mode; fmi3EnterEventMode and fmi3EnterStepMode switch
 * between them. The slave's input clock (pyfmu_build/clocks.py), if any, is ticked by the host in Event Mode
 * (fmi3SetClock, then fmi3UpdateDiscreteStates runs the slave's step over one interval); fmi3DoStep of a clocked
 * slave only advances the time, so its outputs change at the ticks only. A host that does not use event mode
 * cannot tick a clock: such an instantiation is refused (FMI 3.0 requires eventModeUsed for FMUs with clocks).
 *
 * Error semantics (section 2.2.3): a call its state does not allow, or with invalid arguments, returns
 * fmi3Error with a log message and leaves the instance in its state; an error of the slave moves it to
 * Error, where only getting values (to see what went wrong), fmi3GetFMUState/fmi3SetFMUState and their
 * relatives, fmi3Reset and fmi3FreeInstance are allowed; after fmi3Fatal only fmi3FreeInstance.
 */
#include "pyfmu_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_functions.h"
#include "fmu_state.h"
#include "python_api.h"
#include "record.h"
#include "values.h"

/* ------------------------------------------------------------------ the states each function allows */

/* Error too, so that a host can read what went wrong */
#define READABLE3 (S_INITIALIZATION | S_EVENT_MODE | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR \
                   | S_CONTINUOUS_TIME)
/* which variables in which of these states, values.c decides from the slave's settable table (Event Mode as
 * Step Mode: inputs and tunable parameters) */
#define SETTABLE3 (S_INSTANTIATED | S_INITIALIZATION | S_EVENT_MODE | S_STEP_COMPLETE | S_CONTINUOUS_TIME)
/* once initialisation ended */
#define RUNNING3 (S_EVENT_MODE | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)

#define MASK_fmi3SetDebugLogging              ANY3_BUT_FATAL
#define MASK_fmi3FreeInstance                 ANY3
#define MASK_fmi3EnterInitializationMode      S_INSTANTIATED
#define MASK_fmi3ExitInitializationMode       S_INITIALIZATION
/* Continuous-Time Mode is Model Exchange's (fmi3_model_exchange.c) */
#define MASK_fmi3EnterEventMode               (S_STEP_COMPLETE | S_CONTINUOUS_TIME)
#define MASK_fmi3Terminate                    (S_STEP_COMPLETE | S_STEP_FAILED | S_EVENT_MODE | S_CONTINUOUS_TIME)
#define MASK_fmi3Reset                        ANY3_BUT_FATAL
#define MASK_fmi3GetFloat64                   READABLE3
#define MASK_fmi3GetInt32                     READABLE3
#define MASK_fmi3GetInt64                     READABLE3
#define MASK_fmi3GetBoolean                   READABLE3
#define MASK_fmi3GetString                    READABLE3
#define MASK_fmi3SetFloat64                   SETTABLE3
#define MASK_fmi3SetInt32                     SETTABLE3
#define MASK_fmi3SetInt64                     SETTABLE3
#define MASK_fmi3SetBoolean                   SETTABLE3
#define MASK_fmi3SetString                    SETTABLE3
/* the types this FMU has no variables of: any state, the answer is the same */
#define MASK_fmi3GetFloat32                   ANY3
#define MASK_fmi3GetInt8                      ANY3
#define MASK_fmi3GetUInt8                     ANY3
#define MASK_fmi3GetInt16                     ANY3
#define MASK_fmi3GetUInt16                    ANY3
#define MASK_fmi3GetUInt32                    ANY3
#define MASK_fmi3GetUInt64                    ANY3
#define MASK_fmi3GetBinary                    ANY3
#define MASK_fmi3SetFloat32                   ANY3
#define MASK_fmi3SetInt8                      ANY3
#define MASK_fmi3SetUInt8                     ANY3
#define MASK_fmi3SetInt16                     ANY3
#define MASK_fmi3SetUInt16                    ANY3
#define MASK_fmi3SetUInt32                    ANY3
#define MASK_fmi3SetUInt64                    ANY3
#define MASK_fmi3SetBinary                    ANY3
#define MASK_fmi3GetClock                     S_EVENT_MODE
#define MASK_fmi3SetClock                     S_EVENT_MODE
#define MASK_fmi3GetNumberOfVariableDependencies ANY3
#define MASK_fmi3GetVariableDependencies      ANY3
#define MASK_fmi3GetFMUState                  ANY3_BUT_FATAL
#define MASK_fmi3SetFMUState                  ANY3_BUT_FATAL
#define MASK_fmi3FreeFMUState                 ANY3
#define MASK_fmi3SerializedFMUStateSize       ANY3_BUT_FATAL
#define MASK_fmi3SerializeFMUState            ANY3_BUT_FATAL
#define MASK_fmi3DeserializeFMUState          ANY3_BUT_FATAL
#define MASK_fmi3GetDirectionalDerivative     ANY3
#define MASK_fmi3GetAdjointDerivative         ANY3
#define MASK_fmi3EnterConfigurationMode       ANY3
#define MASK_fmi3ExitConfigurationMode        ANY3
/* the interval is known (or NotYetKnown) in every state but Fatal */
#define MASK_fmi3GetIntervalDecimal           ANY3_BUT_FATAL
#define MASK_fmi3GetShiftDecimal              ANY3_BUT_FATAL
#define MASK_fmi3GetIntervalFraction          ANY3
#define MASK_fmi3GetShiftFraction             ANY3
#define MASK_fmi3SetIntervalDecimal           ANY3
#define MASK_fmi3SetIntervalFraction          ANY3
#define MASK_fmi3SetShiftDecimal              ANY3
#define MASK_fmi3SetShiftFraction             ANY3
#define MASK_fmi3EvaluateDiscreteStates       ANY3
#define MASK_fmi3UpdateDiscreteStates         S_EVENT_MODE
#define MASK_fmi3EnterStepMode                S_EVENT_MODE
#define MASK_fmi3GetOutputDerivatives         ANY3
#define MASK_fmi3DoStep                       S_STEP_COMPLETE

Instance *fmi3_enter(fmi3Instance instance, const char *function, int allowed_states) {
    return entered_instance(instance, function, allowed_states);
}

fmi3Status fmi3_unsupported(Instance *inst, const char *function, const char *reason) {
    LOG_ERROR(inst, "%s is not supported: %s", function, reason);
    return fmi3Error;
}

/* ------------------------------------------------------------------ inquiry and logging */

FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                                           const fmi3String categories[]) {
    ENTER3(fmi3SetDebugLogging);
    return (fmi3Status)set_debug_logging(inst, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

/* ------------------------------------------------------------------ creation and destruction */

/* Tell the runtime it serves FMI 3.0 (runtime.use_fmi3), and read the slave's clock (runtime.clock: None or
 * (name, value reference, interval or None)); 0, or -1 after logging why. With the GIL. */
static int load_clock(Instance *inst) {
    PyObject *use_fmi3 = py.PyObject_GetAttrString(inst->runtime, "use_fmi3");
    PyObject *used = use_fmi3 ? py.PyObject_CallObject(use_fmi3, NULL) : NULL;
    int failed = !used;
    decref(used), decref(use_fmi3);
    PyObject *clock = failed ? NULL : py.PyObject_GetAttrString(inst->runtime, "clock");
    failed = !clock;
    if (clock && clock != py.none) {
        PyObject *name = py.PyTuple_GetItem(clock, 0), *vr = py.PyTuple_GetItem(clock, 1);
        PyObject *interval = py.PyTuple_GetItem(clock, 2);
        const char *text = name ? py.PyUnicode_AsUTF8(name) : NULL;
        long reference = vr ? py.PyLong_AsLong(vr) : -1;
        double seconds = interval && interval != py.none ? py.PyFloat_AsDouble(interval) : 0.0;
        if (!text || reference < 0 || !interval || py.PyErr_Occurred()) {
            failed = 1;
        } else {
            inst->has_clock = 1;
            inst->clock_vr = (fmi2ValueReference)reference;
            inst->clock_interval = seconds; /* 0: given by the slave at the end of initialisation */
            snprintf(inst->clock_name, sizeof inst->clock_name, "%s", text);
        }
    }
    if (failed) {
        if (py.PyErr_Occurred()) log_python_exception(inst, fmi2Error, "reading the slave's clock");
        else LOG_ERROR(inst, "the runtime's clock table is malformed");
    }
    decref(clock);
    return failed ? -1 : 0;
}

Instance *fmi3_instantiate(const char *function, fmi3String instanceName, fmi3String instantiationToken,
                           fmi3String resourcePath, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                           fmi3LogMessageCallback logMessage) {
    static const fmi2CallbackFunctions no_fmi2_callbacks;
    /* created before the checks, so that they can log through the host's logger */
    Instance *inst = new_instance(instanceName, &no_fmi2_callbacks, loggingOn);
    if (!inst) return NULL;
    inst->fmi_version = 3;
    inst->log_message3 = logMessage;
    inst->environment3 = instanceEnvironment;
    if (!instanceName || !instanceName[0]) {
        LOG_ERROR(inst, "%s: the instance name is empty or NULL", function);
        goto fail;
    }
    char resources[PYFMU_TEXT];
    if (resourcePath && resourcePath[0]) {
        /* FMI 3.0 passes a path (with a trailing separator), not a URI */
        size_t length = strlen(resourcePath);
        while (length > 1 && resourcePath[length - 1] == '/') --length;
        if (length >= sizeof resources) {
            LOG_ERROR(inst, "%s: the resource path is longer than %zu bytes", function, sizeof resources - 1);
            goto fail;
        }
        memcpy(resources, resourcePath, length);
        resources[length] = '\0';
    } else if (resources_beside_binary(resources, sizeof resources)) {
        LOG_ERROR(inst, "%s: no resourcePath given and no resources directory found beside the binary", function);
        goto fail;
    }
    if (load_fmu(inst, function, resources, instantiationToken, "instantiationToken")) goto fail;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    int failed = load_clock(inst);
    py.PyGILState_Release(gil);
    if (failed) goto fail;
    return inst;
fail:
    free_instance(inst);
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
    fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate) {
    /* the FMU never returns early and provides no intermediate update (the modelDescription says so) */
    (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables, (void)intermediateUpdate;
    Instance *inst = fmi3_instantiate("fmi3InstantiateCoSimulation", instanceName, instantiationToken, resourcePath,
                                      loggingOn, instanceEnvironment, logMessage);
    if (!inst) return NULL;
    if (nRequiredIntermediateVariables > 0) {
        LOG_ERROR(inst, "fmi3InstantiateCoSimulation: %zu required intermediate variables given, but this FMU provides "
                  "no intermediate update (providesIntermediateUpdate=false)", nRequiredIntermediateVariables);
        free_instance(inst);
        return NULL;
    }
    if (inst->has_clock && !eventModeUsed) {
        LOG_ERROR(inst, "fmi3InstantiateCoSimulation: this FMU has the input clock '%s', which a host ticks in Event "
                  "Mode only (FMI 3.0 requires eventModeUsed = true for an FMU with clocks); instantiate it with "
                  "eventModeUsed = true, or use its FMI 2.0 build, where every fmi2DoStep is a sample",
                  inst->clock_name);
        free_instance(inst);
        return NULL;
    }
    inst->event_mode_used = eventModeUsed;
    return inst;
}

/* fmi3FreeInstance returns nothing, and ENTER3 returns fmi3Error: the checked part is here. */
static fmi3Status checked_free_instance(fmi3Instance instance) {
    ENTER3(fmi3FreeInstance);
    free_instance(inst);
    return fmi3OK;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance instance) {
    if (instance) checked_free_instance(instance); /* NULL is ignored like free(NULL) */
}

/* ------------------------------------------------------------------ initialisation, modes, termination */

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    ENTER3(fmi3EnterInitializationMode);
    (void)toleranceDefined, (void)tolerance;
    if (set_experiment(inst, "fmi3EnterInitializationMode", startTime, stopTimeDefined, stopTime)) return fmi3Error;
    inst->state = S_INITIALIZATION;
    inst->dirty = 1;
    return fmi3OK;
}

/* The clock's interval from the slave (runtime.clock_interval), at the end of initialisation. */
static fmi2Status settle_interval(Instance *inst) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *value = NULL;
    fmi2Status status = call_runtime_value(inst, "clock_interval", py.PyTuple_New(0), &value);
    double interval = value ? py.PyFloat_AsDouble(value) : 0.0;
    if (value && (py.PyErr_Occurred() || !(interval > 0.0 && isfinite(interval)))) {
        py.PyErr_Clear();
        LOG_ERROR(inst, "fmi3ExitInitializationMode: the runtime gave no valid interval for the clock '%s'",
                  inst->clock_name);
        status = fmi2Error;
    }
    decref(value);
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) {
        inst->clock_interval = interval;
        inst->interval_read = 0;
    }
    return status;
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ENTER3(fmi3ExitInitializationMode);
    fmi2Status status = refresh_initial_values(inst);
    if (status <= fmi2Warning && inst->has_clock) {
        fmi2Status interval = settle_interval(inst);
        if (interval > status) status = settle(inst, interval);
    }
    if (status <= fmi2Warning) {
        /* Model Exchange goes on in Event Mode, where the host finds the (absent) events at the start */
        inst->state = inst->event_mode_used || inst->model_exchange ? S_EVENT_MODE : S_STEP_COMPLETE;
        inst->time = inst->last_successful_time = inst->start_time;
        inst->clock_active = inst->tick_missed = 0;
        inst->next_tick = inst->start_time; /* the first tick is due at the start */
    }
    return (fmi3Status)status;
}

FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    ENTER3(fmi3EnterEventMode);
    if (!inst->event_mode_used && !inst->model_exchange) {
        LOG_ERROR(inst, "fmi3EnterEventMode: the host instantiated this FMU with eventModeUsed = false, so it stays "
                  "in Step Mode");
        return fmi3Error;
    }
    inst->state = S_EVENT_MODE;
    inst->clock_active = 0;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    ENTER3(fmi3EnterStepMode);
    if (inst->model_exchange) {
        LOG_ERROR(inst, "fmi3EnterStepMode: a Model Exchange instance has no Step Mode; leave Event Mode with "
                  "fmi3EnterContinuousTimeMode");
        return fmi3Error;
    }
    inst->state = S_STEP_COMPLETE;
    inst->clock_active = 0; /* clocks are active only in the Event Mode they were set in */
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance instance) {
    ENTER3(fmi3Terminate);
    return (fmi3Status)terminate_instance(inst, "fmi3Terminate");
}

FMI3_Export fmi3Status fmi3Reset(fmi3Instance instance) {
    ENTER3(fmi3Reset);
    fmi2Status status = reset_instance(inst);
    if (status <= fmi2Warning) {
        inst->clock_active = inst->interval_read = 0;
        PyGILState_STATE gil = py.PyGILState_Ensure();
        inst->has_clock = 0;
        if (load_clock(inst)) status = fmi2Fatal; /* the interval a method gives is unknown again */
        py.PyGILState_Release(gil);
    }
    return (fmi3Status)settle(inst, status);
}

/* ------------------------------------------------------------------ values */

/* 0 when nValues matches nValueReferences (every variable is a scalar), else -1 after logging. */
static int scalar_counts(Instance *inst, const char *function, size_t nValueReferences, size_t nValues) {
    if (nValues == nValueReferences) return 0;
    LOG_ERROR(inst, "%s: nValues is %zu but the %zu value references are scalars (nValues must equal "
              "nValueReferences)", function, nValues, nValueReferences);
    return -1;
}

/* An Enumeration is got and set with fmi3GetInt64/fmi3SetInt64, an Int32 with fmi3GetInt32/fmi3SetInt32 (FMI 3.0):
 * 0 when every value reference that is an Integer is of the kind enumerations says (1: Enumerations, 0: Int32),
 * else -1 after logging. Value references of other types are values.c's to refuse. */
static int integer_kind(Instance *inst, const char *function, const fmi3ValueReference vr[], size_t n,
                        int enumerations) {
    for (size_t i = 0; vr && i < n; ++i) {
        int integer = vr[i] >= inst->n_reals && vr[i] < inst->n_reals + inst->n_integers;
        int enumeration = integer && inst->enum_count[vr[i] - inst->n_reals] != 0;
        if (enumerations ? !enumeration : enumeration) {
            LOG_ERROR(inst, enumerations
                      ? "%s: value reference %u ('%s') is not an Enumeration; this FMU's Int64 variables are its "
                        "Enumerations (an Int32 is got and set with fmi3GetInt32/fmi3SetInt32)"
                      : "%s: value reference %u ('%s') is an Enumeration; FMI 3.0 gets and sets it with "
                        "fmi3GetInt64/fmi3SetInt64", function, vr[i], variable_name(inst, vr[i]));
            return -1;
        }
    }
    return 0;
}

/* Int32 and String have the buffers' (and values.c's) layout; Float64 too (below, for the time). */
#define FMI3_GET_SET(Type, type_id, enumerations)                                                                  \
    FMI3_Export fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],        \
                                         size_t nValueReferences, fmi3##Type values[], size_t nValues) {          \
        ENTER3(fmi3Get##Type);                                                                                     \
        if (scalar_counts(inst, "fmi3Get" #Type, nValueReferences, nValues) ||                                     \
            (enumerations >= 0 && integer_kind(inst, "fmi3Get" #Type, valueReferences, nValueReferences, 0)))      \
            return fmi3Error;                                                                                      \
        return (fmi3Status)get_values(inst, "fmi3Get" #Type, type_id, valueReferences, nValueReferences, values);  \
    }                                                                                                              \
    FMI3_Export fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],        \
                                         size_t nValueReferences, const fmi3##Type values[], size_t nValues) {    \
        ENTER3(fmi3Set##Type);                                                                                     \
        if (scalar_counts(inst, "fmi3Set" #Type, nValueReferences, nValues) ||                                     \
            (enumerations >= 0 && integer_kind(inst, "fmi3Set" #Type, valueReferences, nValueReferences, 0)))      \
            return fmi3Error;                                                                                      \
        return (fmi3Status)set_values(inst, "fmi3Set" #Type, type_id, valueReferences, nValueReferences, values);  \
    }

FMI3_GET_SET(Int32, T_INTEGER, 0)
FMI3_GET_SET(String, T_STRING, -1)

/* The independent variable time has the value reference after every variable (pyfmu_build/clocks.py). */
static fmi3ValueReference time_reference(const Instance *inst) {
    return (fmi3ValueReference)(inst->n_reals + inst->n_integers + inst->n_booleans + inst->n_strings);
}

/* fmi3GetFloat64 answers the independent variable, which importers record (fmusim does), with the instance's time:
 * one value at a time when it is asked for, else in one call. */
FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    ENTER3(fmi3GetFloat64);
    if (scalar_counts(inst, "fmi3GetFloat64", nValueReferences, nValues)) return fmi3Error;
    size_t i = 0;
    while (valueReferences && values && i < nValueReferences && valueReferences[i] != time_reference(inst)) ++i;
    if (i == nValueReferences || !valueReferences || !values)
        return (fmi3Status)get_values(inst, "fmi3GetFloat64", T_REAL, valueReferences, nValueReferences, values);
    fmi2Status status = fmi2OK;
    for (i = 0; i < nValueReferences && status <= fmi2Warning; ++i) {
        if (valueReferences[i] == time_reference(inst)) {
            values[i] = inst->time;
        } else {
            fmi2Status one = get_values(inst, "fmi3GetFloat64", T_REAL, &valueReferences[i], 1, &values[i]);
            if (one > status) status = one;
        }
    }
    return (fmi3Status)status;
}

FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    ENTER3(fmi3SetFloat64);
    if (scalar_counts(inst, "fmi3SetFloat64", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)set_values(inst, "fmi3SetFloat64", T_REAL, valueReferences, nValueReferences, values);
}

/* Boolean (a one-byte C bool here, an int in the buffers) and the Int64 of an Enumeration pass through an int
 * array: on the stack for a few values, else allocated. */
#define SMALL_COUNT 64

static int *int_array(Instance *inst, const char *function, size_t n, int small[SMALL_COUNT]) {
    if (n <= SMALL_COUNT) return small;
    int *array = n < SIZE_MAX / sizeof(int) ? malloc(n * sizeof(int)) : NULL;
    if (!array) LOG_ERROR(inst, "%s: out of memory for %zu values", function, n);
    return array;
}

FMI3_Export fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Boolean values[], size_t nValues) {
    ENTER3(fmi3GetBoolean);
    int small[SMALL_COUNT];
    if (scalar_counts(inst, "fmi3GetBoolean", nValueReferences, nValues)) return fmi3Error;
    int *numbers = int_array(inst, "fmi3GetBoolean", nValueReferences, small);
    if (!numbers) return fmi3Error;
    fmi2Status status = get_values(inst, "fmi3GetBoolean", T_BOOLEAN, valueReferences, nValueReferences,
                                   values ? numbers : NULL);
    for (size_t i = 0; status <= fmi2Warning && i < nValueReferences; ++i) values[i] = numbers[i] != 0;
    if (numbers != small) free(numbers);
    return (fmi3Status)status;
}

FMI3_Export fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Boolean values[], size_t nValues) {
    ENTER3(fmi3SetBoolean);
    int small[SMALL_COUNT];
    if (scalar_counts(inst, "fmi3SetBoolean", nValueReferences, nValues)) return fmi3Error;
    int *numbers = int_array(inst, "fmi3SetBoolean", nValueReferences, small);
    if (!numbers) return fmi3Error;
    for (size_t i = 0; values && i < nValueReferences; ++i) numbers[i] = values[i] ? 1 : 0;
    fmi2Status status = set_values(inst, "fmi3SetBoolean", T_BOOLEAN, valueReferences, nValueReferences,
                                   values ? numbers : NULL);
    if (numbers != small) free(numbers);
    return (fmi3Status)status;
}

FMI3_Export fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, fmi3Int64 values[], size_t nValues) {
    ENTER3(fmi3GetInt64);
    int small[SMALL_COUNT];
    if (scalar_counts(inst, "fmi3GetInt64", nValueReferences, nValues) ||
        integer_kind(inst, "fmi3GetInt64", valueReferences, nValueReferences, 1))
        return fmi3Error;
    int *numbers = int_array(inst, "fmi3GetInt64", nValueReferences, small);
    if (!numbers) return fmi3Error;
    fmi2Status status = get_values(inst, "fmi3GetInt64", T_INTEGER, valueReferences, nValueReferences,
                                   values ? numbers : NULL);
    for (size_t i = 0; status <= fmi2Warning && i < nValueReferences; ++i) values[i] = numbers[i];
    if (numbers != small) free(numbers);
    return (fmi3Status)status;
}

FMI3_Export fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int64 values[], size_t nValues) {
    ENTER3(fmi3SetInt64);
    int small[SMALL_COUNT];
    if (scalar_counts(inst, "fmi3SetInt64", nValueReferences, nValues) ||
        integer_kind(inst, "fmi3SetInt64", valueReferences, nValueReferences, 1))
        return fmi3Error;
    int *numbers = int_array(inst, "fmi3SetInt64", nValueReferences, small);
    if (!numbers) return fmi3Error;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; values && i < nValueReferences; ++i) {
        /* values.c checks 1..N; what does not fit an int is no item's value either */
        numbers[i] = values[i] >= INT32_MIN && values[i] <= INT32_MAX ? (int)values[i] : 0;
        if (values[i] < INT32_MIN || values[i] > INT32_MAX) {
            LOG_ERROR(inst, "fmi3SetInt64: %lld is not a value of the Enumeration of '%s' (value reference %u); "
                      "nothing was set", (long long)values[i], variable_name(inst, valueReferences[i]),
                      valueReferences[i]);
            status = fmi2Error;
            break;
        }
    }
    if (status == fmi2OK)
        status = set_values(inst, "fmi3SetInt64", T_INTEGER, valueReferences, nValueReferences,
                            values ? numbers : NULL);
    if (numbers != small) free(numbers);
    return (fmi3Status)status;
}

/* fmi3OK for no value references, else fmi3Error: the FMU has no variable of the type. */
static fmi3Status no_variables(Instance *inst, const char *function, const char *type,
                               const fmi3ValueReference valueReferences[], size_t nValueReferences) {
    if (nValueReferences == 0) return fmi3OK;
    LOG_ERROR(inst, "%s: unknown value reference %u: this FMU has no %s variables (its types are Float64, Int32, "
              "Enumeration (as Int64), Boolean and String)", function, valueReferences ? valueReferences[0] : 0u, type);
    return fmi3Error;
}

#define FMI3_ABSENT_TYPE(Type)                                                                                     \
    FMI3_Export fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],        \
                                         size_t nValueReferences, fmi3##Type values[], size_t nValues) {          \
        (void)values, (void)nValues;                                                                               \
        ENTER3(fmi3Get##Type);                                                                                     \
        return no_variables(inst, "fmi3Get" #Type, #Type, valueReferences, nValueReferences);                      \
    }                                                                                                              \
    FMI3_Export fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],        \
                                         size_t nValueReferences, const fmi3##Type values[], size_t nValues) {    \
        (void)values, (void)nValues;                                                                               \
        ENTER3(fmi3Set##Type);                                                                                     \
        return no_variables(inst, "fmi3Set" #Type, #Type, valueReferences, nValueReferences);                      \
    }

FMI3_ABSENT_TYPE(Float32)
FMI3_ABSENT_TYPE(Int8)
FMI3_ABSENT_TYPE(UInt8)
FMI3_ABSENT_TYPE(Int16)
FMI3_ABSENT_TYPE(UInt16)
FMI3_ABSENT_TYPE(UInt32)
FMI3_ABSENT_TYPE(UInt64)

FMI3_Export fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                     size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                                     size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    ENTER3(fmi3GetBinary);
    return no_variables(inst, "fmi3GetBinary", "Binary", valueReferences, nValueReferences);
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                     size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                                     size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    ENTER3(fmi3SetBinary);
    return no_variables(inst, "fmi3SetBinary", "Binary", valueReferences, nValueReferences);
}

/* ------------------------------------------------------------------ clocks */

/* 0 when every value reference is the slave's clock, else -1 after logging. */
static int clock_references(Instance *inst, const char *function, const fmi3ValueReference vr[], size_t n,
                            const void *values) {
    if (n && (!vr || !values)) {
        LOG_ERROR(inst, "%s: the valueReferences or values array is NULL with nValueReferences = %zu", function, n);
        return -1;
    }
    for (size_t i = 0; i < n; ++i) {
        if (!inst->has_clock || vr[i] != inst->clock_vr) {
            if (inst->has_clock)
                LOG_ERROR(inst, "%s: value reference %u is not a clock; this FMU's only clock is '%s' (value reference "
                          "%u)", function, vr[i], inst->clock_name, inst->clock_vr);
            else
                LOG_ERROR(inst, "%s: value reference %u is not a clock; this FMU has no clocks", function, vr[i]);
            return -1;
        }
    }
    return 0;
}

FMI3_Export fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Clock values[]) {
    ENTER3(fmi3SetClock);
    if (clock_references(inst, "fmi3SetClock", valueReferences, nValueReferences, values)) return fmi3Error;
    for (size_t i = 0; i < nValueReferences; ++i) inst->clock_active = values[i] ? 1 : 0;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, fmi3Clock values[]) {
    ENTER3(fmi3GetClock);
    if (clock_references(inst, "fmi3GetClock", valueReferences, nValueReferences, values)) return fmi3Error;
    if (nValueReferences == 0) return fmi3OK;
    LOG_ERROR(inst, "fmi3GetClock: '%s' is an input clock, which the host sets (fmi3SetClock); fmi3GetClock reads "
              "output clocks, and this FMU has none", inst->clock_name);
    return fmi3Error;
}

FMI3_Export fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                              size_t nValueReferences, fmi3Float64 intervals[],
                                              fmi3IntervalQualifier qualifiers[]) {
    ENTER3(fmi3GetIntervalDecimal);
    if (clock_references(inst, "fmi3GetIntervalDecimal", valueReferences, nValueReferences, intervals))
        return fmi3Error;
    if (nValueReferences && !qualifiers) {
        LOG_ERROR(inst, "fmi3GetIntervalDecimal: the qualifiers array is NULL");
        return fmi3Error;
    }
    for (size_t i = 0; i < nValueReferences; ++i) {
        /* a method's interval is known once initialisation ended; a constant one always */
        int known = inst->clock_interval > 0.0;
        intervals[i] = inst->clock_interval;
        qualifiers[i] = !known ? fmi3IntervalNotYetKnown : inst->interval_read ? fmi3IntervalUnchanged
                                                                               : fmi3IntervalChanged;
    }
    if (nValueReferences && inst->clock_interval > 0.0) inst->interval_read = 1;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                           size_t nValueReferences, fmi3Float64 shifts[]) {
    ENTER3(fmi3GetShiftDecimal);
    if (clock_references(inst, "fmi3GetShiftDecimal", valueReferences, nValueReferences, shifts)) return fmi3Error;
    for (size_t i = 0; i < nValueReferences; ++i) shifts[i] = 0.0; /* the first tick is at the start time */
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                               size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                               fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions, (void)qualifiers;
    ENTER3(fmi3GetIntervalFraction);
    return fmi3_unsupported(inst, "fmi3GetIntervalFraction",
                            "the clock's interval is decimal (supportsFraction=false)");
}

FMI3_Export fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                            size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    ENTER3(fmi3GetShiftFraction);
    return fmi3_unsupported(inst, "fmi3GetShiftFraction", "the clock's shift is decimal (supportsFraction=false)");
}

FMI3_Export fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                              size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences, (void)nValueReferences, (void)intervals;
    ENTER3(fmi3SetIntervalDecimal);
    return fmi3_unsupported(inst, "fmi3SetIntervalDecimal", "the clock's interval is the FMU's (intervalVariability "
                            "constant or fixed), not the host's");
}

FMI3_Export fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                               size_t nValueReferences, const fmi3UInt64 counters[],
                                               const fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    ENTER3(fmi3SetIntervalFraction);
    return fmi3_unsupported(inst, "fmi3SetIntervalFraction", "the clock's interval is the FMU's, not the host's");
}

FMI3_Export fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                           size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    ENTER3(fmi3SetShiftDecimal);
    return fmi3_unsupported(inst, "fmi3SetShiftDecimal", "the clock's shift is 0, the FMU's");
}

FMI3_Export fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                            size_t nValueReferences, const fmi3UInt64 counters[],
                                            const fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    ENTER3(fmi3SetShiftFraction);
    return fmi3_unsupported(inst, "fmi3SetShiftFraction", "the clock's shift is 0, the FMU's");
}

FMI3_Export fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    ENTER3(fmi3EvaluateDiscreteStates);
    return fmi3_unsupported(inst, "fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates=false");
}

FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                                fmi3Boolean *terminateSimulation,
                                                fmi3Boolean *nominalsOfContinuousStatesChanged,
                                                fmi3Boolean *valuesOfContinuousStatesChanged,
                                                fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    ENTER3(fmi3UpdateDiscreteStates);
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsOfContinuousStatesChanged ||
        !valuesOfContinuousStatesChanged || !nextEventTimeDefined || !nextEventTime) {
        LOG_ERROR(inst, "fmi3UpdateDiscreteStates: an output argument is NULL; pass the addresses of the six results");
        return fmi3Error;
    }
    fmi2Status status = fmi2OK;
    if (inst->clock_active) {
        /* the tick: one sample of the slave over the interval, from the inputs the host set in this Event Mode */
        inst->clock_active = 0;
        inst->next_tick = inst->time + inst->clock_interval;
        status = step_slave(inst, inst->time, inst->clock_interval);
        if (status == fmi2Discard) inst->terminate_requested = 1;
        status = settle(inst, status);
    }
    *discreteStatesNeedUpdate = fmi3False;
    *terminateSimulation = inst->terminate_requested ? fmi3True : fmi3False;
    *nominalsOfContinuousStatesChanged = *valuesOfContinuousStatesChanged = fmi3False;
    /* the host schedules the ticks of an input clock, and the slave has no time events of its own */
    *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    return (fmi3Status)status;
}

/* ------------------------------------------------------------------ FMU state */

FMI3_Export fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ENTER3(fmi3GetFMUState);
    return (fmi3Status)entry_get_state(inst, "fmi3GetFMUState", FMUState);
}

FMI3_Export fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    ENTER3(fmi3SetFMUState);
    fmi2Status status = entry_set_state(inst, "fmi3SetFMUState", FMUState);
    if (status <= fmi2Warning) {
        inst->clock_active = 0;       /* a clock is activated anew in the restored Event Mode */
        inst->next_tick = INFINITY;   /* the state does not say when the next tick is due: no check until one */
    }
    return (fmi3Status)status;
}

FMI3_Export fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ENTER3(fmi3FreeFMUState);
    return (fmi3Status)entry_free_state(inst, "fmi3FreeFMUState", FMUState);
}

FMI3_Export fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    ENTER3(fmi3SerializedFMUStateSize);
    return (fmi3Status)entry_state_size(inst, "fmi3SerializedFMUStateSize", FMUState, size);
}

FMI3_Export fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                             size_t size) {
    ENTER3(fmi3SerializeFMUState);
    return (fmi3Status)entry_serialize(inst, "fmi3SerializeFMUState", "fmi3SerializedFMUStateSize", FMUState,
                                       serializedState, size);
}

FMI3_Export fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                               fmi3FMUState *FMUState) {
    ENTER3(fmi3DeserializeFMUState);
    return (fmi3Status)entry_deserialize(inst, "fmi3DeserializeFMUState", serializedState, size, FMUState);
}

/* ------------------------------------------------------------------ not provided */

FMI3_Export fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                                           size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    ENTER3(fmi3GetNumberOfVariableDependencies);
    return fmi3_unsupported(inst, "fmi3GetNumberOfVariableDependencies",
                            "the dependencies are those of the modelDescription's ModelStructure");
}

FMI3_Export fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                                   size_t elementIndicesOfDependent[],
                                                   fmi3ValueReference independents[],
                                                   size_t elementIndicesOfIndependents[],
                                                   fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    ENTER3(fmi3GetVariableDependencies);
    return fmi3_unsupported(inst, "fmi3GetVariableDependencies",
                            "the dependencies are those of the modelDescription's ModelStructure");
}

FMI3_Export fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                                    size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                                    const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                                    size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    ENTER3(fmi3GetDirectionalDerivative);
    return fmi3_unsupported(inst, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives=false");
}

FMI3_Export fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                                size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                                const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                                size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    ENTER3(fmi3GetAdjointDerivative);
    return fmi3_unsupported(inst, "fmi3GetAdjointDerivative", "providesAdjointDerivatives=false");
}

FMI3_Export fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    ENTER3(fmi3EnterConfigurationMode);
    return fmi3_unsupported(inst, "fmi3EnterConfigurationMode", "this FMU has no structural parameters");
}

FMI3_Export fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    ENTER3(fmi3ExitConfigurationMode);
    return fmi3_unsupported(inst, "fmi3ExitConfigurationMode", "this FMU has no structural parameters");
}

FMI3_Export fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                                size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                                size_t nValues) {
    (void)valueReferences, (void)nValueReferences, (void)orders, (void)values, (void)nValues;
    ENTER3(fmi3GetOutputDerivatives);
    return fmi3_unsupported(inst, "fmi3GetOutputDerivatives", "the FMU provides no output derivatives "
                            "(maxOutputDerivativeOrder=0)");
}

/* ------------------------------------------------------------------ stepping */

/* The step of a clocked slave (do_step's advance): nothing runs, the outputs hold. fmi2Warning, once per instance,
 * when the step from t over h passes the tick that was due without the host ticking it (a host in event mode that
 * sets no clock: its clocked outputs would hold silently); else fmi2OK. The due time is compared with a tolerance
 * of 1e-9 intervals, for a host that sums its step sizes. */
static fmi2Status hold_outputs(Instance *inst, double t, double h) {
    double end = t + h;
    if (inst->tick_missed || !(end > inst->next_tick + 1e-9 * inst->clock_interval)) return fmi2OK;
    inst->tick_missed = 1;
    log_message(inst, fmi2Warning, "logStatusWarning", "fmi3DoStep: the clock '%s' was due at t = %.17g (interval "
                "%.17g) but the host did not tick it; a host ticks an input clock in Event Mode (fmi3EnterEventMode, "
                "fmi3SetClock, fmi3UpdateDiscreteStates), and until it does the clocked outputs hold their values "
                "(reported once)", inst->clock_name, inst->next_tick, inst->clock_interval);
    return fmi2Warning;
}

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                                  fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER3(fmi3DoStep);
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime) {
        LOG_ERROR(inst, "fmi3DoStep: an output argument is NULL; pass the addresses of eventHandlingNeeded, "
                  "terminateSimulation, earlyReturn and lastSuccessfulTime");
        return fmi3Error;
    }
    /* a clocked slave samples at the ticks (fmi3UpdateDiscreteStates): between them its outputs hold */
    fmi2Status status = do_step(inst, "fmi3DoStep", currentCommunicationPoint, communicationStepSize,
                                inst->has_clock ? hold_outputs : step_slave);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = inst->terminate_requested ? fmi3True : fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = inst->last_successful_time;
    return (fmi3Status)status;
}
