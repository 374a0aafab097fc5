/*
 * fmi2_functions.c - the FMI 2.0 co-simulation entry points, the only symbols the binary exports.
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

#include "fmu_state.h"
#include "instance.h"
#include "python_api.h"
#include "record.h"
#include "values.h"

/* ------------------------------------------------------------------ the states each function allows */

#define ANY (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR | S_FATAL)
#define ANY_BUT_FATAL (ANY & ~S_FATAL)
/* Terminated and Error too, so that a host can read what went wrong */
#define READABLE (S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
/* which variables in which of these states, values.c decides from the slave's settable table */
#define SETTABLE (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE)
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
#define MASK_fmi2Terminate                   (S_STEP_COMPLETE | S_STEP_FAILED | S_ERROR)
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

static Instance *enter(fmi2Component c, const char *function, int allowed_states) {
    Instance *inst = (Instance *)c;
    if (!inst || inst->magic != PYFMU_MAGIC) {
        /* not an instance, so no logger */
        fprintf(stderr, "[pyfmu] %s called with an invalid instance pointer\n", function);
        return NULL;
    }
    if (!(inst->state & allowed_states)) {
        LOG_ERROR(inst, "%s is not allowed in state %s", function, state_name(inst->state));
        return NULL;
    }
    return inst;
}

/* At the start of every entry point taking an instance (the parameter c): declares inst,
 * or returns fmi2Error for a pointer that is no instance or a call its state does not allow. */
#define ENTER(function)                                          \
    Instance *const inst = enter(c, #function, MASK_##function); \
    if (!inst) return fmi2Error

/* The end of a call that refused the host's request without harm to the instance (a bad FMU state,
 * one that cannot be serialized): only a fatal outcome changes its state. */
static fmi2Status refused(Instance *inst, fmi2Status status) {
    if (status == fmi2Fatal) return settle(inst, status);
    deliver_interrupt(inst);
    return status;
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
    if (nCategories > 0 && !categories) {
        LOG_ERROR(inst, "fmi2SetDebugLogging: categories is NULL but nCategories is %zu", nCategories);
        return fmi2Error;
    }
    unsigned mask = 0;
    for (size_t i = 0; i < nCategories; ++i) {
        unsigned bit = categories[i] ? category_bit(categories[i]) : 0;
        if (!bit) {
            LOG_ERROR(inst, "fmi2SetDebugLogging: unknown log category '%s' (known: logInfo, logStatusWarning, "
                      "logStatusDiscard, logStatusError, logStatusFatal)", categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
        mask |= bit;
    }
    inst->logging_on = loggingOn != fmi2False;
    inst->categories = nCategories ? mask : ALL_CATEGORIES;
    return fmi2OK;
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
    if (fmuType != fmi2CoSimulation) {
        LOG_ERROR(inst, "fmi2Instantiate: this FMU supports co-simulation only (fmuType %d requested)", (int)fmuType);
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
    Record rec;
    char error[2 * PYFMU_TEXT];
    if (read_record(resources, &rec, error, sizeof error)) {
        LOG_ERROR(inst, "fmi2Instantiate: %s", error);
        goto fail;
    }
    if (!fmuGUID || strcmp(fmuGUID, rec.guid) != 0) {
        LOG_ERROR(inst, "fmi2Instantiate: wrong GUID '%s'; this FMU is %s", fmuGUID ? fmuGUID : "(null)", rec.guid);
        goto fail;
    }
    if (ensure_python(&rec, error, sizeof error)) {
        LOG_ERROR(inst, "fmi2Instantiate: %s", error);
        goto fail;
    }
    if (attach_slave(inst, resources)) goto fail;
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
    if (stopTimeDefined && stopTime < startTime) {
        LOG_ERROR(inst, "fmi2SetupExperiment: stopTime %.17g is before startTime %.17g", stopTime, startTime);
        return fmi2Error;
    }
    inst->start_time = inst->time = inst->last_successful_time = startTime;
    return fmi2OK;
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
        inst->state = S_STEP_COMPLETE;
        inst->time = inst->last_successful_time = inst->start_time;
    }
    return status;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER(fmi2Terminate);
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = call_runtime(inst, "terminate", py.PyTuple_New(0), "fmi2Terminate");
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) inst->state = S_TERMINATED;
    return settle(inst, status);
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    ENTER(fmi2Reset);
    fmi2Status status = reset_slave(inst);
    if (status <= fmi2Warning) {
        inst->state = S_INSTANTIATED;
        inst->start_time = inst->time = inst->last_successful_time = 0.0;
        inst->terminate_requested = 0;
        inst->dirty = 0;
    }
    return settle(inst, status);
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
    if (!state_capable(inst, "fmi2GetFMUstate")) return fmi2Error;
    if (!FMUstate) {
        LOG_ERROR(inst, "fmi2GetFMUstate: FMUstate is NULL");
        return fmi2Error;
    }
    /* a non-NULL *FMUstate is a state to overwrite (FMI 2.0) */
    SavedState *saved = NULL;
    if (*FMUstate && !(saved = checked_state(inst, "fmi2GetFMUstate", *FMUstate))) return fmi2Error;
    return settle(inst, save_state(inst, saved, FMUstate));
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER(fmi2SetFMUstate);
    if (!state_capable(inst, "fmi2SetFMUstate")) return fmi2Error;
    SavedState *saved = checked_state(inst, "fmi2SetFMUstate", FMUstate);
    if (!saved) return fmi2Error;
    /* a state the slave's restore refuses leaves the instance as it was (the runtime rolls back) */
    return refused(inst, restore_state(inst, saved));
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(fmi2FreeFMUstate);
    if (!FMUstate || !*FMUstate) return fmi2OK;
    SavedState *saved = checked_state(inst, "fmi2FreeFMUstate", *FMUstate);
    if (!saved) return fmi2Error;
    free_state(saved);
    *FMUstate = NULL;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ENTER(fmi2SerializedFMUstateSize);
    if (!state_capable(inst, "fmi2SerializedFMUstateSize")) return fmi2Error;
    SavedState *saved = checked_state(inst, "fmi2SerializedFMUstateSize", FMUstate);
    if (!saved) return fmi2Error;
    const char *bytes;
    size_t length;
    fmi2Status status = refused(inst, serialized_bytes(inst, "fmi2SerializedFMUstateSize", saved, size, &bytes, &length));
    if (status <= fmi2Warning) *size = length;
    return status;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    ENTER(fmi2SerializeFMUstate);
    if (!state_capable(inst, "fmi2SerializeFMUstate")) return fmi2Error;
    SavedState *saved = checked_state(inst, "fmi2SerializeFMUstate", FMUstate);
    if (!saved) return fmi2Error;
    const char *bytes;
    size_t length;
    fmi2Status status = refused(inst, serialized_bytes(inst, "fmi2SerializeFMUstate", saved, serializedState, &bytes,
                                                       &length));
    if (status > fmi2Warning) return status;
    if (size != length) {
        LOG_ERROR(inst, "fmi2SerializeFMUstate: size is %zu but fmi2SerializedFMUstateSize gives %zu", size, length);
        return fmi2Error;
    }
    memcpy(serializedState, bytes, length);
    return status;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate) {
    ENTER(fmi2DeSerializeFMUstate);
    if (!state_capable(inst, "fmi2DeSerializeFMUstate")) return fmi2Error;
    /* the instance is not touched: a refused state leaves it as it was */
    return refused(inst, read_serialized(inst, serializedState, size, FMUstate));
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
    if (!(communicationStepSize > 0.0 && isfinite(communicationStepSize))) {
        LOG_ERROR(inst, "fmi2DoStep: communicationStepSize must be positive and finite, got %.17g", communicationStepSize);
        return fmi2Error;
    }
    if (!isfinite(currentCommunicationPoint)) {
        LOG_ERROR(inst, "fmi2DoStep: currentCommunicationPoint must be finite, got %.17g", currentCommunicationPoint);
        return fmi2Error;
    }
    fmi2Status status = step_slave(inst, currentCommunicationPoint, communicationStepSize);
    if (status <= fmi2Warning) {
        inst->time = inst->last_successful_time = currentCommunicationPoint + communicationStepSize;
    } else if (status == fmi2Discard) {
        /* the slave refused the step: the host may only read values and terminate */
        inst->state = S_STEP_FAILED;
        inst->terminate_requested = 1;
        inst->last_successful_time = currentCommunicationPoint;
    }
    return settle(inst, status);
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
