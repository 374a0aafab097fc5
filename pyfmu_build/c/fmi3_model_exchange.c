/*
 * fmi3_model_exchange.c - the FMI 3.0 Model Exchange entry points of a slave with continuous states
 * (slave.py's state_derivatives), the FMI 3.0 counterpart of fmi2_model_exchange.c: the host integrates, setting
 * the time and the states and reading the derivatives (continuous.c evaluates the slave's derivatives(time) when
 * they are stale). There are no events: no event indicators, fmi3UpdateDiscreteStates (fmi3_functions.c) reports
 * nothing to do, fmi3CompletedIntegratorStep never asks for Event Mode.
 *
 * The rows below are FMI 3.0 section 3.2's state table for these functions; those shared with co-simulation
 * (fmi3EnterEventMode, fmi3Get/Set*, FMU states, fmi3Terminate, ...) have theirs in fmi3_functions.c. Every
 * function here also refuses an instance that was instantiated for co-simulation.
 */
#include "pyfmu_internal.h"

#include "continuous.h"
#include "fmi3_functions.h"

#define STATES_READABLE3 (S_INITIALIZATION | S_EVENT_MODE | S_CONTINUOUS_TIME | S_TERMINATED | S_ERROR)
#define MASK_fmi3EnterContinuousTimeMode       S_EVENT_MODE
#define MASK_fmi3CompletedIntegratorStep       S_CONTINUOUS_TIME
#define MASK_fmi3SetTime                       (S_EVENT_MODE | S_CONTINUOUS_TIME)
#define MASK_fmi3SetContinuousStates           S_CONTINUOUS_TIME
#define MASK_fmi3GetContinuousStateDerivatives STATES_READABLE3
#define MASK_fmi3GetEventIndicators            STATES_READABLE3
#define MASK_fmi3GetContinuousStates           STATES_READABLE3
#define MASK_fmi3GetNominalsOfContinuousStates (S_INSTANTIATED | STATES_READABLE3)
#define MASK_fmi3GetNumberOfEventIndicators    ANY3_BUT_FATAL
#define MASK_fmi3GetNumberOfContinuousStates   ANY3_BUT_FATAL

/* ENTER3, and the instance must be a Model Exchange one. */
#define ENTER3_ME(function)                                                                                      \
    ENTER3(function);                                                                                            \
    if (!inst->model_exchange) {                                                                                 \
        LOG_ERROR(inst, "%s: this instance was instantiated for co-simulation (fmi3InstantiateCoSimulation); the " \
                  "Model Exchange functions need fmi3InstantiateModelExchange", #function);                     \
        return fmi3Error;                                                                                        \
    }

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn,
                                                      fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage) {
    (void)visible;
    Instance *inst = fmi3_instantiate("fmi3InstantiateModelExchange", instanceName, instantiationToken, resourcePath,
                                      loggingOn, instanceEnvironment, logMessage);
    if (!inst) return NULL;
    if (!inst->n_states) {
        LOG_ERROR(inst, "fmi3InstantiateModelExchange: this FMU provides co-simulation only: its slave declares no "
                  "continuous states (state_derivatives), so there is nothing for a Model Exchange host to integrate");
        free_instance(inst);
        return NULL;
    }
    if (inst->has_clock) {
        /* the builder refuses such a slave (builder.check_expressible); a hand-made FMU may still try */
        LOG_ERROR(inst, "fmi3InstantiateModelExchange: the slave has the clock '%s', which this FMU ticks in "
                  "co-simulation only", inst->clock_name);
        free_instance(inst);
        return NULL;
    }
    inst->model_exchange = 1;
    return inst;
}

/* ------------------------------------------------------------------ modes */

FMI3_Export fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    ENTER3_ME(fmi3EnterContinuousTimeMode);
    inst->state = S_CONTINUOUS_TIME;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER3_ME(fmi3CompletedIntegratorStep);
    if (!enterEventMode || !terminateSimulation) {
        LOG_ERROR(inst, "fmi3CompletedIntegratorStep: %s is NULL",
                  enterEventMode ? "terminateSimulation" : "enterEventMode");
        return fmi3Error;
    }
    *enterEventMode = fmi3False; /* no step events */
    *terminateSimulation = fmi3False;
    inst->last_successful_time = inst->time;
    return fmi3OK;
}

/* ------------------------------------------------------------------ time and states */

FMI3_Export fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    ENTER3_ME(fmi3SetTime);
    return (fmi3Status)me_set_time(inst, "fmi3SetTime", time);
}

FMI3_Export fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                               size_t nContinuousStates) {
    ENTER3_ME(fmi3SetContinuousStates);
    return (fmi3Status)me_set_states(inst, "fmi3SetContinuousStates", continuousStates, nContinuousStates);
}

FMI3_Export fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                               size_t nContinuousStates) {
    ENTER3_ME(fmi3GetContinuousStates);
    return (fmi3Status)me_get_states(inst, "fmi3GetContinuousStates", continuousStates, nContinuousStates);
}

FMI3_Export fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                                         size_t nContinuousStates) {
    ENTER3_ME(fmi3GetContinuousStateDerivatives);
    return (fmi3Status)me_get_derivatives(inst, "fmi3GetContinuousStateDerivatives", derivatives, nContinuousStates);
}

FMI3_Export fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                                         size_t nContinuousStates) {
    ENTER3_ME(fmi3GetNominalsOfContinuousStates);
    return (fmi3Status)me_get_nominals(inst, "fmi3GetNominalsOfContinuousStates", nominals, nContinuousStates);
}

FMI3_Export fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                              size_t nEventIndicators) {
    (void)eventIndicators;
    ENTER3_ME(fmi3GetEventIndicators);
    return (fmi3Status)me_get_event_indicators(inst, "fmi3GetEventIndicators", nEventIndicators);
}

/* How many: the outputs are pointers, so NULL is refused. */
static fmi3Status count_of(Instance *inst, const char *function, size_t *out, size_t count) {
    if (!out) {
        LOG_ERROR(inst, "%s: the output argument is NULL", function);
        return fmi3Error;
    }
    *out = count;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    ENTER3_ME(fmi3GetNumberOfContinuousStates);
    return count_of(inst, "fmi3GetNumberOfContinuousStates", nContinuousStates, inst->n_states);
}

FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    ENTER3_ME(fmi3GetNumberOfEventIndicators);
    return count_of(inst, "fmi3GetNumberOfEventIndicators", nEventIndicators, 0);
}
