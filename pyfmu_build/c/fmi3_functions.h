/*
 * fmi3_functions.h - what the FMI 3.0 entry points share: the checked entry of every function taking an
 * instance (one state machine, read through each function's MASK_<function>), the instantiation every
 * interface type goes through, and the refusal of what is not provided.
 *
 * fmi3_functions.c holds the common and co-simulation functions, fmi3_other_interfaces.c those of the
 * interface types this FMU does not provide. The instance, its values and its FMU states are the
 * version-independent ones (instance.h, values.h, fmu_state.h): fmi3Status has the values of fmi2Status
 * (OK, Warning, Discard, Error, Fatal), fmi3ValueReference is fmi2ValueReference's 32 bits, fmi3Float64 and
 * fmi3Int32 are the buffers' double and int; fmi3Boolean (a C bool) and the Int64 of an Enumeration are
 * converted at the entry.
 */
#ifndef PYFMU_FMI3_FUNCTIONS_H
#define PYFMU_FMI3_FUNCTIONS_H

#include "instance.h"

#include "fmi3Functions.h"

/* FMI 3.0 co-simulation's states on the instance's bits: StepMode is S_STEP_COMPLETE, StepDiscarded
 * S_STEP_FAILED (instance_state_name gives the FMI 3.0 names). */
#define ANY3 (S_INSTANTIATED | S_INITIALIZATION | S_EVENT_MODE | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED \
              | S_ERROR | S_FATAL | S_CONTINUOUS_TIME)
#define ANY3_BUT_FATAL (ANY3 & ~S_FATAL)

/* inst for instance when it is an instance in one of allowed_states, else NULL after logging why (on stderr
 * for a pointer that is no instance, since it has no logger). */
Instance *fmi3_enter(fmi3Instance instance, const char *function, int allowed_states);

/* At the start of every FMI 3.0 entry point taking an instance (the parameter instance): declares inst, or
 * returns fmi3Error for a pointer that is no instance or a call its state does not allow. */
#define ENTER3(function)                                                     \
    Instance *const inst = fmi3_enter(instance, #function, MASK_##function); \
    if (!inst) return fmi3Error

/* An instance in state Instantiated with its slave attached, for the fmi3Instantiate<interface> named
 * function, or NULL after logging why through logMessage (the empty name, a resource path that is no
 * directory with an FMU's record, a wrong instantiation token, no usable Python, a slave that fails to load). */
Instance *fmi3_instantiate(const char *function, fmi3String instanceName, fmi3String instantiationToken,
                           fmi3String resourcePath, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                           fmi3LogMessageCallback logMessage);

/* fmi3Error after logging that function is not provided, and why. */
fmi3Status fmi3_unsupported(Instance *inst, const char *function, const char *reason);

#endif
