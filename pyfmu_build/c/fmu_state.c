/*
 * fmu_state.c - taking, restoring and serializing FMU states.
 *
 * The runtime writes and reads serialized states (pyfmu_build/state_format.py: magic, version,
 * GUID, variable layout, plain-data payload, SHA-256), the part the C side keeps (FMI state, times,
 * flags) included, so that every byte is covered by the checksum and checked before anything of
 * it is used. Nothing here parses the bytes.
 */
#include "fmu_state.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "python_api.h"

/* tells a state from a stray pointer a host passes */
#define PYFMU_STATE_MAGIC 0x53544154u

struct SavedState {
    unsigned magic;
    PyObject *python_state, *serialized;
    int state, terminate_requested, dirty;
    double time, last_successful_time;
};

int state_capable(Instance *inst, const char *function) {
    if (inst->can_get_and_set_state) return 1;
    LOG_ERROR(inst, "%s is not supported: the slave sets can_get_and_set_state = False", function);
    return 0;
}

SavedState *checked_state(Instance *inst, const char *function, fmi2FMUstate state) {
    SavedState *saved = (SavedState *)state;
    if (!saved || saved->magic != PYFMU_STATE_MAGIC) {
        LOG_ERROR(inst, "%s: the FMU state pointer is NULL or not a state of this FMU", function);
        return NULL;
    }
    return saved;
}

fmi2Status save_state(Instance *inst, const char *function, SavedState *saved, fmi2FMUstate *FMUstate) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *python_state = NULL;
    fmi2Status status = call_runtime_value(inst, "get_state", py.PyTuple_New(0), &python_state);
    if (status <= fmi2Warning) {
        /* the state holds the slave's values: the host's view must match them from here on */
        fmi2Status pulled = pull_values(inst, function);
        if (pulled > status) status = pulled;
    }
    if (python_state && status <= fmi2Warning) {
        if (!saved && !(saved = calloc(1, sizeof *saved))) {
            LOG_ERROR(inst, "%s: out of memory", function);
            status = fmi2Error;
        } else {
            decref(saved->python_state);
            decref(saved->serialized); /* a reused state: its old bytes are stale */
            saved->serialized = NULL;
            saved->magic = PYFMU_STATE_MAGIC;
            saved->python_state = python_state;
            python_state = NULL;
            saved->state = inst->state;
            saved->terminate_requested = inst->terminate_requested;
            saved->dirty = inst->dirty;
            saved->time = inst->time;
            saved->last_successful_time = inst->last_successful_time;
            *FMUstate = saved;
        }
    }
    decref(python_state);
    py.PyGILState_Release(gil);
    return status;
}

fmi2Status restore_state(Instance *inst, const char *function, const SavedState *saved) {
    /* Event Mode is also a co-simulation state in FMI 3.0, for an instance whose host uses event mode */
    int model_exchange = (saved->state & S_CONTINUOUS_TIME) ||
                         ((saved->state & S_EVENT_MODE) && !inst->event_mode_used);
    if (model_exchange != inst->model_exchange && (saved->state & (S_EVENT_MODE | S_CONTINUOUS_TIME | S_STEP_COMPLETE |
                                                                   S_STEP_FAILED))) {
        LOG_ERROR(inst, "%s: the state was taken in %s, a %s state, but this instance was instantiated "
                  "for %s; nothing was changed", function, instance_state_name(inst, saved->state), model_exchange ? "Model Exchange" : "co-simulation",
                  inst->model_exchange ? "Model Exchange" : "co-simulation");
        return fmi2Error;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = call_runtime(inst, "set_state", py.Py_BuildValue("(O)", saved->python_state), NULL);
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) {
        inst->state = saved->state;
        inst->terminate_requested = saved->terminate_requested;
        inst->dirty = saved->dirty;
        inst->time = saved->time;
        inst->last_successful_time = saved->last_successful_time;
    }
    return status;
}

void free_state(SavedState *saved) {
    /* after the host's interpreter ended, its objects are gone with it */
    if (python_usable()) {
        PyGILState_STATE gil = py.PyGILState_Ensure();
        decref(saved->python_state);
        decref(saved->serialized);
        py.PyGILState_Release(gil);
    }
    saved->magic = 0;
    free(saved);
}

fmi2Status serialized_bytes(Instance *inst, const char *function, SavedState *saved, const void *out,
                            const char **bytes, size_t *length) {
    *bytes = NULL;
    *length = 0;
    if (!out) {
        LOG_ERROR(inst, "%s: the output argument is NULL", function);
        return fmi2Error;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = fmi2OK;
    if (!saved->serialized) {
        PyObject *request = py.Py_BuildValue("(O(iiidd))", saved->python_state, saved->state,
                                             saved->terminate_requested, saved->dirty, saved->time,
                                             saved->last_successful_time);
        status = call_runtime_value(inst, "serialize", request ? py.Py_BuildValue("(O)", request) : NULL,
                                    &saved->serialized);
        decref(request);
    }
    char *data = NULL;
    Py_ssize_t size = 0;
    if (status <= fmi2Warning && py.PyBytes_AsStringAndSize(saved->serialized, &data, &size)) {
        py.PyErr_Clear();
        LOG_ERROR(inst, "%s: the runtime did not return bytes", function);
        status = fmi2Error;
    }
    py.PyGILState_Release(gil);
    *bytes = data;
    *length = (size_t)size;
    return status;
}

/* *number from the Python int or float item i of tuple; 0, or -1 (an error set or a wrong type). */
static int tuple_long(PyObject *tuple, Py_ssize_t i, long *number) {
    PyObject *item = py.PyTuple_GetItem(tuple, i);
    *number = item ? py.PyLong_AsLong(item) : -1;
    return !item || (*number == -1 && py.PyErr_Occurred()) ? -1 : 0;
}

static int tuple_double(PyObject *tuple, Py_ssize_t i, double *number) {
    PyObject *item = py.PyTuple_GetItem(tuple, i);
    *number = item ? py.PyFloat_AsDouble(item) : -1.0;
    return !item || (*number == -1.0 && py.PyErr_Occurred()) ? -1 : 0;
}

fmi2Status read_serialized(Instance *inst, const char *function, const fmi2Byte bytes[], size_t size,
                           fmi2FMUstate *FMUstate) {
    if (!bytes || !FMUstate) {
        LOG_ERROR(inst, "%s: the %s argument is NULL", function, bytes ? "FMUstate" : "serializedState");
        return fmi2Error;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *data = py.PyBytes_FromStringAndSize(bytes, (Py_ssize_t)size);
    PyObject *result = NULL;
    fmi2Status status = call_runtime_value(inst, "deserialize", data ? py.Py_BuildValue("(O)", data) : NULL, &result);
    decref(data);
    /* result = (python_state, (state, terminate_requested, dirty, time, last_successful_time)), checked by
     * the runtime; the C side reads the numbers back */
    PyObject *python_state = result ? py.PyTuple_GetItem(result, 0) : NULL;
    PyObject *wrapper = result ? py.PyTuple_GetItem(result, 1) : NULL;
    long state = 0, terminate_requested = 0, dirty = 0;
    double time = 0.0, last_successful_time = 0.0;
    if (result && status <= fmi2Warning &&
        (!python_state || !wrapper || tuple_long(wrapper, 0, &state) || tuple_long(wrapper, 1, &terminate_requested) ||
         tuple_long(wrapper, 2, &dirty) || tuple_double(wrapper, 3, &time) ||
         tuple_double(wrapper, 4, &last_successful_time) || state <= 0 || state == S_FATAL ||
         state > S_CONTINUOUS_TIME || (state & (state - 1)) != 0)) {
        py.PyErr_Clear();
        LOG_ERROR(inst, "%s: the runtime returned a malformed state", function);
        status = fmi2Error;
    }
    SavedState *saved = NULL;
    if (result && status <= fmi2Warning && !(saved = calloc(1, sizeof *saved))) {
        LOG_ERROR(inst, "%s: out of memory", function);
        status = fmi2Error;
    }
    if (saved) {
        py.Py_IncRef(python_state);
        saved->magic = PYFMU_STATE_MAGIC;
        saved->python_state = python_state;
        saved->time = time;
        saved->last_successful_time = last_successful_time;
        saved->state = (int)state;
        saved->terminate_requested = terminate_requested != 0;
        saved->dirty = dirty != 0;
        *FMUstate = saved;
    }
    decref(result);
    py.PyGILState_Release(gil);
    return status > fmi2Warning ? status : fmi2OK;
}

/* ------------------------------------------------------------------ the entry points' bodies (fmu_state.h) */

/* FMUstate as a state of a slave that allows them, else NULL after logging why. */
static SavedState *usable_state(Instance *inst, const char *function, void *FMUstate) {
    return state_capable(inst, function) ? checked_state(inst, function, FMUstate) : NULL;
}

fmi2Status entry_refused(Instance *inst, fmi2Status status) {
    if (status == fmi2Fatal) return settle(inst, status);
    deliver_interrupt(inst);
    return status;
}

fmi2Status entry_get_state(Instance *inst, const char *function, void **FMUstate) {
    if (!state_capable(inst, function)) return fmi2Error;
    if (!FMUstate) {
        LOG_ERROR(inst, "%s: FMUstate is NULL", function);
        return fmi2Error;
    }
    /* a non-NULL *FMUstate is a state to overwrite */
    SavedState *saved = NULL;
    if (*FMUstate && !(saved = checked_state(inst, function, *FMUstate))) return fmi2Error;
    return settle(inst, save_state(inst, function, saved, FMUstate));
}

fmi2Status entry_set_state(Instance *inst, const char *function, void *FMUstate) {
    SavedState *saved = usable_state(inst, function, FMUstate);
    if (!saved) return fmi2Error;
    /* a state the slave's restore refuses leaves the instance as it was (the runtime rolls back) */
    return entry_refused(inst, restore_state(inst, function, saved));
}

fmi2Status entry_free_state(Instance *inst, const char *function, void **FMUstate) {
    if (!FMUstate || !*FMUstate) return fmi2OK;
    SavedState *saved = checked_state(inst, function, *FMUstate);
    if (!saved) return fmi2Error;
    free_state(saved);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status entry_state_size(Instance *inst, const char *function, void *FMUstate, size_t *size) {
    SavedState *saved = usable_state(inst, function, FMUstate);
    if (!saved) return fmi2Error;
    const char *bytes;
    size_t length;
    fmi2Status status = entry_refused(inst, serialized_bytes(inst, function, saved, size, &bytes, &length));
    if (status <= fmi2Warning) *size = length;
    return status;
}

fmi2Status entry_serialize(Instance *inst, const char *function, const char *size_function, void *FMUstate,
                           void *bytes, size_t size) {
    SavedState *saved = usable_state(inst, function, FMUstate);
    if (!saved) return fmi2Error;
    const char *serialized;
    size_t length;
    fmi2Status status = entry_refused(inst, serialized_bytes(inst, function, saved, bytes, &serialized, &length));
    if (status > fmi2Warning) return status;
    if (size != length) {
        LOG_ERROR(inst, "%s: size is %zu but %s gives %zu", function, size, size_function, length);
        return fmi2Error;
    }
    memcpy(bytes, serialized, length);
    return status;
}

fmi2Status entry_deserialize(Instance *inst, const char *function, const void *bytes, size_t size, void **FMUstate) {
    if (!state_capable(inst, function)) return fmi2Error;
    /* the instance is not touched: a refused state leaves it as it was */
    return entry_refused(inst, read_serialized(inst, function, bytes, size, FMUstate));
}
