/*
 * fmi2_model_exchange.c - the FMI 2.0 Model Exchange entry points of a slave with continuous states
 * (slave.py's state_derivatives). The host integrates: it sets the time and the states, reads the
 * derivatives (continuous.c evaluates the slave's derivatives(time) when they are stale), and calls
 * fmi2CompletedIntegratorStep after each of its steps. The slave has no events: numberOfEventIndicators
 * is 0, fmi2NewDiscreteStates reports nothing to do, fmi2CompletedIntegratorStep never asks for Event Mode.
 *
 * The rows below are FMI 2.0.4 section 3.2.3's state table for these functions; the functions both
 * interfaces share (fmi2Get/Set*, FMU states, fmi2Terminate, ...) have theirs in fmi2_functions.c. Every
 * function here also refuses an instance that was instantiated for co-simulation.
 */
#include "pyfmu_internal.h"

#include "continuous.h"
#include "fmi2_entry.h"

#define MASK_fmi2EnterEventMode (S_EVENT_MODE | S_CONTINUOUS_TIME)
#define MASK_fmi2NewDiscreteStates S_EVENT_MODE
#define MASK_fmi2EnterContinuousTimeMode S_EVENT_MODE
#define MASK_fmi2CompletedIntegratorStep S_CONTINUOUS_TIME
#define MASK_fmi2SetTime (S_EVENT_MODE | S_CONTINUOUS_TIME)
#define MASK_fmi2SetContinuousStates S_CONTINUOUS_TIME
#define MASK_fmi2GetEventIndicators (S_INITIALIZATION | S_EVENT_MODE | S_CONTINUOUS_TIME | S_TERMINATED | S_ERROR)
#define MASK_fmi2GetContinuousStates MASK_fmi2GetEventIndicators
#define MASK_fmi2GetDerivatives (S_EVENT_MODE | S_CONTINUOUS_TIME | S_TERMINATED | S_ERROR)
#define MASK_fmi2GetNominalsOfContinuousStates \
    (S_INSTANTIATED | S_EVENT_MODE | S_CONTINUOUS_TIME | S_TERMINATED | S_ERROR)

/* ENTER, and the instance must be a Model Exchange one (a co-simulation instance passes through
 * Initialization, Terminated and Error too). */
#define ENTER_ME(function)                                                                                      \
    ENTER(function);                                                                                            \
    if (!inst->model_exchange) {                                                                                \
        LOG_ERROR(inst, "%s: this instance was instantiated for co-simulation (fmuType fmi2CoSimulation); the " \
                  "Model Exchange functions need fmuType fmi2ModelExchange", #function);                       \
        return fmi2Error;                                                                                       \
    }

/* ------------------------------------------------------------------ modes */

FMI2_Export fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ENTER_ME(fmi2EnterEventMode);
    inst->state = S_EVENT_MODE;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *fmi2eventInfo) {
    ENTER_ME(fmi2NewDiscreteStates);
    if (!fmi2eventInfo) {
        LOG_ERROR(inst, "fmi2NewDiscreteStates: fmi2eventInfo is NULL");
        return fmi2Error;
    }
    /* no events: the event iteration ends at once, with nothing changed and no time event ahead */
    fmi2eventInfo->newDiscreteStatesNeeded = fmi2False;
    fmi2eventInfo->terminateSimulation = fmi2False;
    fmi2eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    fmi2eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    fmi2eventInfo->nextEventTimeDefined = fmi2False;
    fmi2eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ENTER_ME(fmi2EnterContinuousTimeMode);
    inst->state = S_CONTINUOUS_TIME;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER_ME(fmi2CompletedIntegratorStep);
    if (!enterEventMode || !terminateSimulation) {
        LOG_ERROR(inst, "fmi2CompletedIntegratorStep: %s is NULL",
                  enterEventMode ? "terminateSimulation" : "enterEventMode");
        return fmi2Error;
    }
    *enterEventMode = fmi2False; /* no step events */
    *terminateSimulation = fmi2False;
    inst->last_successful_time = inst->time;
    return fmi2OK;
}

/* ------------------------------------------------------------------ time and states */

FMI2_Export fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    ENTER_ME(fmi2SetTime);
    return me_set_time(inst, "fmi2SetTime", time);
}

FMI2_Export fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    ENTER_ME(fmi2SetContinuousStates);
    return me_set_states(inst, "fmi2SetContinuousStates", x, nx);
}

FMI2_Export fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    ENTER_ME(fmi2GetContinuousStates);
    return me_get_states(inst, "fmi2GetContinuousStates", x, nx);
}

FMI2_Export fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    ENTER_ME(fmi2GetDerivatives);
    return me_get_derivatives(inst, "fmi2GetDerivatives", derivatives, nx);
}

FMI2_Export fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    ENTER_ME(fmi2GetNominalsOfContinuousStates);
    return me_get_nominals(inst, "fmi2GetNominalsOfContinuousStates", x_nominal, nx);
}

FMI2_Export fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators;
    ENTER_ME(fmi2GetEventIndicators);
    return me_get_event_indicators(inst, "fmi2GetEventIndicators", ni);
}
