/*
 * fmi2_functions.c - the FMI 2.0 co-simulation entry points (those Model Exchange shares included); with
 * fmi2_model_exchange.c's, the only symbols the binary exports.
 *
 * Laid out like the Modelica Reference-FMUs' src/fmi2Functions.c: one table of the states each
 * function allows, and one checked entry (ENTER) at the start of every function taking an
 * instance, so that the state machine is read in one place. The entry points check their
 * arguments and move the instance between states; the work is done in values.c, fmu_state.c and
 * instance.c.
 */
#include "pyfmu_internal.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi2_entry.h"
#include "fmu_state.h"
#include "python_api.h"
#include "record.h"
#include "values.h"

/* ------------------------------------------------------------------ the states each function allows */

/* Terminated and Error too, so that a host can read what went wrong; Event and Continuous-Time Mode are
 * Model Exchange's (fmi2_model_exchange.c has its own functions' rows) */
#define READABLE (S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR | S_EVENT_MODE \
                  | S_CONTINUOUS_TIME)
/* which variables in which of these states, values.c decides from the slave's settable table */
#define SETTABLE (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_EVENT_MODE | S_CONTINUOUS_TIME)
/* a step's status exists once stepping began */
#define STEPPED (S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)

/* FMI 2.0.4 section 4.2.4 (the co-simulation state machine). Fatal allows only freeing, and the
 * unsupported functions, which say that they are. fmi2GetTypesPlatform, fmi2GetVersion and
 * fmi2Instantiate take no instance and have no row. */
#define MASK_fmi2SetDebugLogging             ANY_BUT_FATAL
#define MASK_fmi2FreeInstance                ANY
#define MASK_fmi2SetupExperiment             S_INSTANTIATED
#define MASK_fmi2EnterInitializationMode     S_INSTANTIATED
#define MASK_fmi2ExitInitializationMode      S_INITIALIZATION
#define MASK_fmi2Terminate                   (S_STEP_COMPLETE | S_STEP_FAILED | S_ERROR | S_EVENT_MODE | S_CONTINUOUS_TIME)
#define MASK_fmi2Reset                       ANY_BUT_FATAL
#define MASK_fmi2GetReal                     READABLE
#define MASK_fmi2GetInteger                  READABLE
#define MASK_fmi2GetBoolean                  READABLE
#define MASK_fmi2GetString                   READABLE
#define MASK_fmi2SetReal                     SETTABLE
#define MASK_fmi2SetInteger                  SETTABLE
#define MASK_fmi2SetBoolean                  SETTABLE
#define MASK_fmi2SetString                   SETTABLE
#define MASK_fmi2GetFMUstate                 ANY_BUT_FATAL
#define MASK_fmi2SetFMUstate                 ANY_BUT_FATAL
#define MASK_fmi2FreeFMUstate                ANY
#define MASK_fmi2SerializedFMUstateSize      ANY_BUT_FATAL
#define MASK_fmi2SerializeFMUstate           ANY_BUT_FATAL
#define MASK_fmi2DeSerializeFMUstate         ANY_BUT_FATAL
#define MASK_fmi2GetDirectionalDerivative    ANY
#define MASK_fmi2SetRealInputDerivatives     ANY
#define MASK_fmi2GetRealOutputDerivatives    ANY
#define MASK_fmi2DoStep                      S_STEP_COMPLETE
#define MASK_fmi2CancelStep                  ANY
#define MASK_fmi2GetStatus                   STEPPED
#define MASK_fmi2GetRealStatus               STEPPED
#define MASK_fmi2GetIntegerStatus            STEPPED
#define MASK_fmi2GetBooleanStatus            STEPPED
#define MASK_fmi2GetStringStatus             STEPPED

Instance *fmi2_enter(fmi2Component c, const char *function, int allowed_states) {
    return entered_instance(c, function, allowed_states);
}

static fmi2Status unsupported(Instance *inst, const char *function, const char *reason) {
    LOG_ERROR(inst, "%s is not supported: %s", function, reason);
    return fmi2Error;
}

/* ------------------------------------------------------------------ inquiry and logging */

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[]) {
    ENTER(fmi2SetDebugLogging);
    return set_debug_logging(inst, "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories, categories);
}

/* ------------------------------------------------------------------ creation and destruction */

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)visible;
    if (!functions) {
        fprintf(stderr, "[pyfmu %s] fmi2Instantiate: the callback functions structure is NULL\n",
                instanceName ? instanceName : "?");
        return NULL;
    }
    /* created before the checks, so that they can log through the host's logger */
    Instance *inst = new_instance(instanceName, functions, loggingOn != fmi2False);
    if (!inst) return NULL;
    if (!instanceName || !instanceName[0]) {
        LOG_ERROR(inst, "fmi2Instantiate: the instance name is empty or NULL");
        goto fail;
    }
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        LOG_ERROR(inst, "fmi2Instantiate: fmuType %d is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)",
                  (int)fmuType);
        goto fail;
    }
    char resources[PYFMU_TEXT];
    if (fmuResourceLocation && fmuResourceLocation[0]) {
        if (decode_uri(fmuResourceLocation, resources, sizeof resources)) {
            LOG_ERROR(inst, "fmi2Instantiate: cannot use the resource location '%s' (expected a file: URI)",
                      fmuResourceLocation);
            goto fail;
        }
    } else if (resources_beside_binary(resources, sizeof resources)) {
        LOG_ERROR(inst, "fmi2Instantiate: no fmuResourceLocation given and no resources directory found beside the binary");
        goto fail;
    }
    if (load_fmu(inst, "fmi2Instantiate", resources, fmuGUID, "GUID")) goto fail;
    if (fmuType == fmi2ModelExchange && !inst->n_states) {
        LOG_ERROR(inst, "fmi2Instantiate: this FMU supports co-simulation only: its slave declares no continuous states "
                  "(state_derivatives), so there is nothing for a Model Exchange host to integrate");
        goto fail;
    }
    inst->model_exchange = fmuType == fmi2ModelExchange;
    return inst;
fail:
    free_instance(inst);
    return NULL;
}

/* fmi2FreeInstance returns nothing, and ENTER returns fmi2Error: the checked part is here. */
static fmi2Status checked_free_instance(fmi2Component c) {
    ENTER(fmi2FreeInstance);
    free_instance(inst);
    return fmi2OK;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    if (c) checked_free_instance(c); /* NULL is ignored like free(NULL) */
}

/* ------------------------------------------------------------------ initialisation and termination */

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ENTER(fmi2SetupExperiment);
    (void)toleranceDefined, (void)tolerance;
    return set_experiment(inst, "fmi2SetupExperiment", startTime, stopTimeDefined, stopTime);
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER(fmi2EnterInitializationMode);
    inst->state = S_INITIALIZATION;
    inst->dirty = 1;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER(fmi2ExitInitializationMode);
    fmi2Status status = refresh_initial_values(inst);
    if (status <= fmi2Warning) {
        /* Model Exchange goes on in Event Mode, where the host finds the (absent) events at the start */
        inst->state = inst->model_exchange ? S_EVENT_MODE : S_STEP_COMPLETE;
        inst->time = inst->last_successful_time = inst->start_time;
    }
    return status;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER(fmi2Terminate);
    return terminate_instance(inst, "fmi2Terminate");
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    ENTER(fmi2Reset);
    return reset_instance(inst);
}

/* ------------------------------------------------------------------ values */

/* The eight functions differ in the type only; values.c has the one body. */
#define FMI2_GET_SET(Type, type_id)                                                                              \
    FMI2_Export fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,             \
                                         fmi2##Type value[]) {                                                   \
        ENTER(fmi2Get##Type);                                                                                    \
        return get_values(inst, "fmi2Get" #Type, type_id, vr, nvr, value);                                       \
    }                                                                                                            \
    FMI2_Export fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,             \
                                         const fmi2##Type value[]) {                                             \
        ENTER(fmi2Set##Type);                                                                                    \
        return set_values(inst, "fmi2Set" #Type, type_id, vr, nvr, value);                                       \
    }

FMI2_GET_SET(Real, T_REAL)
FMI2_GET_SET(Integer, T_INTEGER)
FMI2_GET_SET(Boolean, T_BOOLEAN)
FMI2_GET_SET(String, T_STRING)

/* ------------------------------------------------------------------ FMU state */

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(fmi2GetFMUstate);
    return entry_get_state(inst, "fmi2GetFMUstate", FMUstate);
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER(fmi2SetFMUstate);
    return entry_set_state(inst, "fmi2SetFMUstate", FMUstate);
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(fmi2FreeFMUstate);
    return entry_free_state(inst, "fmi2FreeFMUstate", FMUstate);
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ENTER(fmi2SerializedFMUstateSize);
    return entry_state_size(inst, "fmi2SerializedFMUstateSize", FMUstate, size);
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    ENTER(fmi2SerializeFMUstate);
    return entry_serialize(inst, "fmi2SerializeFMUstate", "fmi2SerializedFMUstateSize", FMUstate, serializedState,
                           size);
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate) {
    ENTER(fmi2DeSerializeFMUstate);
    return entry_deserialize(inst, "fmi2DeSerializeFMUstate", serializedState, size, FMUstate);
}

/* ------------------------------------------------------------------ derivatives (not provided) */

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                                    const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    ENTER(fmi2GetDirectionalDerivative);
    return unsupported(inst, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative=false");
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    ENTER(fmi2SetRealInputDerivatives);
    return unsupported(inst, "fmi2SetRealInputDerivatives", "the FMU does not interpolate inputs (canInterpolateInputs=false)");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    ENTER(fmi2GetRealOutputDerivatives);
    return unsupported(inst, "fmi2GetRealOutputDerivatives", "the FMU provides no output derivatives (maxOutputDerivativeOrder=0)");
}

/* ------------------------------------------------------------------ stepping */

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER(fmi2DoStep);
    return do_step(inst, "fmi2DoStep", currentCommunicationPoint, communicationStepSize, step_slave);
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    ENTER(fmi2CancelStep);
    return unsupported(inst, "fmi2CancelStep", "fmi2DoStep runs synchronously and never returns fmi2Pending");
}

/* ------------------------------------------------------------------ status inquiry */

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    ENTER(fmi2GetStatus);
    (void)value;
    LOG_ERROR(inst, "fmi2GetStatus(%d): fmi2DoStep never returns fmi2Pending, so there is no asynchronous status", (int)s);
    return fmi2Error;
}

/* The FMI 2.0 name of a status kind, for messages. */
static const char *status_kind_name(fmi2StatusKind s) {
    switch (s) {
    case fmi2DoStepStatus: return "fmi2DoStepStatus";
    case fmi2PendingStatus: return "fmi2PendingStatus";
    case fmi2LastSuccessfulTime: return "fmi2LastSuccessfulTime";
    case fmi2Terminated: return "fmi2Terminated";
    default: return "no fmi2StatusKind";
    }
}

/* 0 for a good call of fmi2Get<type>Status (the kind it defines, a value to write), else 1 after logging
 * what is wrong in FMI 2.0's terms. */
static int status_arguments_wrong(Instance *inst, const char *function, fmi2StatusKind s, fmi2StatusKind defined,
                                  const void *value) {
    if (s != defined) {
        LOG_ERROR(inst, "%s: status kind %d (%s) has no value of this type; FMI 2.0 defines only %s (%d) for %s",
                  function, (int)s, status_kind_name(s), status_kind_name(defined), (int)defined, function);
        return 1;
    }
    if (!value) {
        LOG_ERROR(inst, "%s(%s): the value argument is NULL; pass the address of the variable to receive the status",
                  function, status_kind_name(s));
        return 1;
    }
    return 0;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    ENTER(fmi2GetRealStatus);
    if (status_arguments_wrong(inst, "fmi2GetRealStatus", s, fmi2LastSuccessfulTime, value)) return fmi2Error;
    *value = inst->last_successful_time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    ENTER(fmi2GetIntegerStatus);
    (void)value;
    LOG_ERROR(inst, "fmi2GetIntegerStatus(%d): FMI 2.0 defines no integer status", (int)s);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    ENTER(fmi2GetBooleanStatus);
    if (status_arguments_wrong(inst, "fmi2GetBooleanStatus", s, fmi2Terminated, value)) return fmi2Error;
    *value = inst->terminate_requested ? fmi2True : fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    ENTER(fmi2GetStringStatus);
    (void)value;
    LOG_ERROR(inst, "fmi2GetStringStatus(%d): fmi2DoStep never returns fmi2Pending, so nothing is pending", (int)s);
    return fmi2Error;
}
