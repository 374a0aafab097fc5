/*
 * fmi3_other_interfaces.c - the FMI 3.0 functions of the interface type this FMU does not provide (Scheduled
 * Execution; Model Exchange is fmi3_model_exchange.c's). An FMI 3.0 binary exports every fmi3 function
 * (importers such as FMPy bind them all when they load it): these instantiate nothing, or return fmi3Error
 * with the reason.
 */
#include "pyfmu_internal.h"

#include <stdio.h>

#include "fmi3_functions.h"

/* Log through the host's logger, which is all there is before an instance exists. */
static void refuse_instantiation(fmi3String instanceName, fmi3InstanceEnvironment instanceEnvironment,
                                 fmi3LogMessageCallback logMessage, const char *function, const char *interface) {
    char text[256];
    snprintf(text, sizeof text, "%s: this FMU does not provide %s (instantiate it with "
             "fmi3InstantiateCoSimulation)", function, interface);
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", text);
    else fprintf(stderr, "[pyfmu %s] logStatusError: %s\n", instanceName ? instanceName : "?", text);
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn, (void)clockUpdate;
    (void)lockPreemption, (void)unlockPreemption;
    refuse_instantiation(instanceName, instanceEnvironment, logMessage, "fmi3InstantiateScheduledExecution",
                         "Scheduled Execution");
    return NULL;
}

#define MASK_fmi3ActivateModelPartition        ANY3

FMI3_Export fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                                  fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    ENTER3(fmi3ActivateModelPartition);
    return fmi3_unsupported(inst, "fmi3ActivateModelPartition", "this FMU provides co-simulation (and Model "
                            "Exchange for a slave with continuous states), not Scheduled Execution");
}
