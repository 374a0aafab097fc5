/*
 * continuous.h - Model Exchange: a slave's continuous states and their derivatives (slave.py's
 * state_derivatives), which the host integrates.
 *
 * The states and derivatives are Real variables, so they live in the instance's Real buffer: the host's
 * SetContinuousStates writes the states' entries (marked changed, so they reach the slave's __dict__ at
 * the next call into Python), GetDerivatives reads the derivatives' entries. The slave's derivatives(time)
 * runs only when something it depends on changed since it last ran (a state, an input, a parameter, the
 * time, a restored FMU state, setup): one call into Python per evaluation, however many Get calls follow.
 * The entry points (fmi2_model_exchange.c) check their arguments and the state machine; this file holds
 * what does not depend on the FMI version.
 */
#ifndef PYFMU_CONTINUOUS_H
#define PYFMU_CONTINUOUS_H

#include "instance.h"

/* The runtime's continuous_states and state_derivatives tables, and runtime.derivatives; builds
 * evaluate_pull. 0, or -1 after logging why. With the GIL. */
int load_continuous_states(Instance *inst);

/* Before a Get: setup() in initialisation mode when the host set something since it ran
 * (refresh_initial_values), then, in Model Exchange, derivatives() when the values it depends on changed. */
fmi2Status refresh_values(Instance *inst);

/* Model Exchange: make the derivatives (and the outputs and locals derivatives() computes) match the states,
 * inputs and time, calling the slave when they do not; a derivative that is not finite is fmi2Error naming
 * it (evaluate_slave checks every value it reads back). Outside initialisation, Event and Continuous-Time Mode
 * it leaves the buffers as they are. */
fmi2Status evaluate_derivatives(Instance *inst);

/* The bodies of the Model Exchange entry points after their state check, for both FMI versions (function names
 * the entry point in messages): each checks its arguments (n the number of continuous states, the array not NULL),
 * else fmi2Error after logging what is wrong, nothing changed. */
/* The host's time (finite); the derivatives are stale when it changed. */
fmi2Status me_set_time(Instance *inst, const char *function, double time);
/* The host's states, each checked finite first (nothing is set otherwise). */
fmi2Status me_set_states(Instance *inst, const char *function, const double x[], size_t n);
/* The states (in initialisation mode, what setup() makes of what the host set). */
fmi2Status me_get_states(Instance *inst, const char *function, double x[], size_t n);
/* The derivatives, evaluated first when stale (refresh_values). */
fmi2Status me_get_derivatives(Instance *inst, const char *function, double dx[], size_t n);
/* 1.0 per state: the slave declares no nominal values, and 1.0 is FMI's default. */
fmi2Status me_get_nominals(Instance *inst, const char *function, double nominals[], size_t n);
/* There are no event indicators: n must be 0. */
fmi2Status me_get_event_indicators(Instance *inst, const char *function, size_t n);

#endif
