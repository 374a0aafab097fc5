/*
 * fmu_state.c - taking, restoring and serializing FMU states.
 *
 * A serialized state is a fixed header (the C side's part) followed by the runtime's pickle of
 * the slave; the header's magic and size fields let fmi2DeSerializeFMUstate refuse foreign bytes.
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

static const char SERIAL_MAGIC[8] = {'P', 'Y', 'F', 'M', 'U', 'S', 'T', '1'};

typedef struct {
    char magic[8];
    double time, last_successful_time;
    int32_t state, terminate_requested, dirty, reserved;
    uint64_t payload_size;
} SerialHeader;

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

fmi2Status save_state(Instance *inst, SavedState *saved, fmi2FMUstate *FMUstate) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *python_state = NULL;
    fmi2Status status = call_runtime_value(inst, "get_state", NULL, &python_state);
    if (status <= fmi2Warning) {
        /* the state holds the slave's values: the host's view must match them from here on */
        fmi2Status pulled = pull_values(inst, "fmi2GetFMUstate");
        if (pulled > status) status = pulled;
    }
    if (python_state && status <= fmi2Warning) {
        if (!saved && !(saved = calloc(1, sizeof *saved))) {
            LOG_ERROR(inst, "fmi2GetFMUstate: out of memory");
            status = fmi2Error;
        } else {
            decref(saved->python_state);
            decref(saved->serialized); /* a reused state: its old pickle is stale */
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

fmi2Status restore_state(Instance *inst, const SavedState *saved) {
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

fmi2Status serialized_payload(Instance *inst, const char *function, SavedState *saved, const void *out,
                              const char **payload, size_t *length) {
    if (!out) {
        LOG_ERROR(inst, "%s: the output argument is NULL", function);
        return fmi2Error;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = fmi2OK;
    if (!saved->serialized) status = call_runtime_value(inst, "serialize", saved->python_state, &saved->serialized);
    char *data = NULL;
    Py_ssize_t size = 0;
    if (status <= fmi2Warning && py.PyBytes_AsStringAndSize(saved->serialized, &data, &size)) {
        py.PyErr_Clear();
        LOG_ERROR(inst, "%s: the runtime did not return bytes", function);
        status = fmi2Error;
    }
    py.PyGILState_Release(gil);
    *payload = data;
    *length = (size_t)size;
    return status;
}

size_t serialized_size(size_t length) {
    return sizeof(SerialHeader) + length;
}

void write_serialized(const SavedState *saved, const char *payload, size_t length, fmi2Byte out[]) {
    SerialHeader header;
    memset(&header, 0, sizeof header); /* hosts store and compare these bytes: none uninitialised */
    memcpy(header.magic, SERIAL_MAGIC, sizeof SERIAL_MAGIC);
    header.time = saved->time;
    header.last_successful_time = saved->last_successful_time;
    header.state = saved->state;
    header.terminate_requested = saved->terminate_requested;
    header.dirty = saved->dirty;
    header.payload_size = (uint64_t)length;
    memcpy(out, &header, sizeof header);
    memcpy(out + sizeof header, payload, length);
}

fmi2Status read_serialized(Instance *inst, const fmi2Byte bytes[], size_t size, fmi2FMUstate *FMUstate) {
    SerialHeader header;
    if (!bytes || !FMUstate || size < sizeof header) {
        LOG_ERROR(inst, "fmi2DeSerializeFMUstate: NULL argument or %zu bytes, fewer than a state header", size);
        return fmi2Error;
    }
    memcpy(&header, bytes, sizeof header);
    int known_state = header.state > 0 && header.state < S_FATAL && (header.state & (header.state - 1)) == 0;
    if (memcmp(header.magic, SERIAL_MAGIC, sizeof SERIAL_MAGIC) != 0 || header.payload_size != size - sizeof header ||
        !known_state) {
        LOG_ERROR(inst, "fmi2DeSerializeFMUstate: the %zu bytes are not a serialized state of a pyfmu_build FMU", size);
        return fmi2Error;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *payload = py.PyBytes_FromStringAndSize(bytes + sizeof header, (Py_ssize_t)header.payload_size);
    PyObject *python_state = NULL;
    fmi2Status status = payload ? call_runtime_value(inst, "deserialize", payload, &python_state)
                                : consume_messages(inst, NULL, "deserialize");
    decref(payload);
    SavedState *saved = NULL;
    if (python_state && status <= fmi2Warning && !(saved = calloc(1, sizeof *saved))) status = fmi2Error;
    if (saved) {
        saved->magic = PYFMU_STATE_MAGIC;
        saved->python_state = python_state;
        saved->time = header.time;
        saved->last_successful_time = header.last_successful_time;
        saved->state = header.state;
        saved->terminate_requested = header.terminate_requested;
        saved->dirty = header.dirty;
        *FMUstate = saved;
    } else {
        decref(python_state);
    }
    py.PyGILState_Release(gil);
    return status > fmi2Warning ? status : fmi2OK;
}
