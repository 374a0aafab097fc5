/*
 * continuous.c - Model Exchange's continuous states and derivatives (continuous.h says how they work).
 */
#include "continuous.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "python_api.h"

/* A value reference of the runtime's table at index i, checked to be a Real's; -1 when it is not. With the GIL. */
static long real_reference(Instance *inst, PyObject *table, Py_ssize_t i) {
    PyObject *item = py.PyTuple_GetItem(table, i); /* borrowed */
    long vr = item ? py.PyLong_AsLong(item) : -1;
    if (vr < 0 || (size_t)vr >= inst->n_reals) {
        py.PyErr_Clear();
        return -1;
    }
    return vr;
}

int load_continuous_states(Instance *inst) {
    PyObject *states = py.PyObject_GetAttrString(inst->runtime, "continuous_states");
    PyObject *derivatives = states ? py.PyObject_GetAttrString(inst->runtime, "state_derivatives") : NULL;
    inst->derivatives = derivatives ? py.PyObject_GetAttrString(inst->runtime, "derivatives") : NULL;
    Py_ssize_t n = derivatives ? py.PyTuple_Size(states) : -1;
    int failed = !inst->derivatives || n < 0 || py.PyTuple_Size(derivatives) != n;
    if (!failed) {
        inst->n_states = (size_t)n;
        inst->state_vr = calloc((size_t)n + 1, sizeof(fmi2ValueReference));
        inst->derivative_vr = calloc((size_t)n + 1, sizeof(fmi2ValueReference));
        inst->evaluate_pull = calloc(inst->n_step_pull + 1, sizeof(fmi2ValueReference));
        failed = !inst->state_vr || !inst->derivative_vr || !inst->evaluate_pull;
    }
    unsigned char *is_state = failed ? NULL : calloc(inst->n_reals + 1, 1);
    failed = failed || !is_state;
    for (Py_ssize_t i = 0; !failed && i < n; ++i) {
        long state = real_reference(inst, states, i), derivative = real_reference(inst, derivatives, i);
        failed = state < 0 || derivative < 0;
        if (!failed) {
            inst->state_vr[i] = (fmi2ValueReference)state, inst->derivative_vr[i] = (fmi2ValueReference)derivative;
            is_state[state] = 1;
        }
    }
    /* what derivatives() may change, without the states: those belong to the host (it sets them before each
     * evaluation), and reading them back would hand it whatever the slave assigned to them */
    for (size_t i = 0; !failed && i < inst->n_step_pull; ++i) {
        fmi2ValueReference vr = inst->step_pull[i];
        if (vr >= inst->n_reals || !is_state[vr]) inst->evaluate_pull[inst->n_evaluate_pull++] = vr;
    }
    free(is_state);
    if (failed && !py.PyErr_Occurred()) LOG_ERROR(inst, "the runtime's continuous-state tables are malformed");
    decref(states), decref(derivatives);
    return failed ? -1 : 0;
}

fmi2Status evaluate_derivatives(Instance *inst) {
    if (inst->evaluated || !inst->model_exchange ||
        !(inst->state & (S_INITIALIZATION | S_EVENT_MODE | S_CONTINUOUS_TIME)))
        return fmi2OK;
    /* a derivative that is not finite is refused as it is read back (evaluate_slave, like every value a slave
     * computes), so that none leaves with fmi2OK */
    fmi2Status status = evaluate_slave(inst);
    if (status <= fmi2Warning) inst->evaluated = 1;
    return settle(inst, status);
}

fmi2Status refresh_values(Instance *inst) {
    fmi2Status status = refresh_initial_values(inst);
    if (status > fmi2Warning) return status;
    fmi2Status evaluated = evaluate_derivatives(inst);
    return evaluated > status ? evaluated : status;
}

/* 0 when array is not NULL and n is the number of continuous states, else -1 after logging what is wrong; what
 * names the array in the message ("x", "derivatives", ...). */
static int check_state_vector(Instance *inst, const char *function, const char *what, const void *array, size_t n) {
    if (n != inst->n_states) {
        LOG_ERROR(inst, "%s: the length of %s is %zu, but this FMU has %zu continuous states", function, what, n,
                  inst->n_states);
        return -1;
    }
    if (n && !array) {
        LOG_ERROR(inst, "%s: %s is NULL", function, what);
        return -1;
    }
    return 0;
}

fmi2Status me_set_time(Instance *inst, const char *function, double time) {
    if (!isfinite(time)) {
        LOG_ERROR(inst, "%s: the time must be finite, got %.17g", function, time);
        return fmi2Error;
    }
    if (time != inst->time) inst->evaluated = 0;
    inst->time = time;
    return fmi2OK;
}

fmi2Status me_set_states(Instance *inst, const char *function, const double x[], size_t n) {
    if (check_state_vector(inst, function, "the state vector", x, n)) return fmi2Error;
    for (size_t i = 0; i < n; ++i)
        if (!isfinite(x[i])) {
            LOG_ERROR(inst, "%s: x[%zu], the state %s, is %.17g; a state must be finite (nothing was set)", function, i,
                      variable_name(inst, inst->state_vr[i]), x[i]);
            return fmi2Error;
        }
    for (size_t i = 0; i < n; ++i) {
        fmi2ValueReference vr = inst->state_vr[i];
        /* unchanged states need no copy into the slave, and leave the derivatives valid */
        if (memcmp(&inst->reals[vr], &x[i], sizeof x[i]) != 0) {
            inst->reals[vr] = x[i];
            mark_changed(inst, vr);
        }
    }
    return fmi2OK;
}

fmi2Status me_get_states(Instance *inst, const char *function, double x[], size_t n) {
    if (check_state_vector(inst, function, "the state vector", x, n)) return fmi2Error;
    fmi2Status status = refresh_initial_values(inst);
    if (status > fmi2Warning) return status;
    for (size_t i = 0; i < n; ++i) x[i] = inst->reals[inst->state_vr[i]];
    return status;
}

fmi2Status me_get_derivatives(Instance *inst, const char *function, double dx[], size_t n) {
    if (check_state_vector(inst, function, "the derivative vector", dx, n)) return fmi2Error;
    fmi2Status status = refresh_values(inst);
    if (status > fmi2Warning) return status;
    for (size_t i = 0; i < n; ++i) dx[i] = inst->reals[inst->derivative_vr[i]];
    return status;
}

fmi2Status me_get_nominals(Instance *inst, const char *function, double nominals[], size_t n) {
    if (check_state_vector(inst, function, "the nominal vector", nominals, n)) return fmi2Error;
    for (size_t i = 0; i < n; ++i) nominals[i] = 1.0;
    return fmi2OK;
}

fmi2Status me_get_event_indicators(Instance *inst, const char *function, size_t n) {
    if (n == 0) return fmi2OK;
    LOG_ERROR(inst, "%s: the number of event indicators asked for is %zu, but this FMU has none "
              "(numberOfEventIndicators=\"0\")", function, n);
    return fmi2Error;
}
