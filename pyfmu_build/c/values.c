/*
 * values.c - fmi2Get/Set of Real, Integer, Boolean and String. Reals, Integers and Booleans are
 * copied between the host's arrays and the instance's buffers; Strings live in the slave's
 * __dict__, so they are converted under the GIL and can fail per value. An Enumeration is got and
 * set as an Integer, the item's value; a value that is not one of its items is refused.
 */
#include "values.h"

#include <stdlib.h>
#include <string.h>

#include "continuous.h"
#include "python_api.h"

static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean", "String"};

/* Settable bits of Instance.settable, the same values as pyfmu_build/variables.py SET_*. */
enum { PYFMU_SET_INSTANTIATED = 1, PYFMU_SET_INITIALIZATION = 2, PYFMU_SET_STEP = 4 };

static void type_range(const Instance *inst, ValueType type, size_t *offset, size_t *count) {
    size_t counts[] = {inst->n_reals, inst->n_integers, inst->n_booleans, inst->n_strings};
    *offset = 0;
    for (ValueType t = T_REAL; t < type; ++t) *offset += counts[t];
    *count = counts[type];
}

/* Validates the arguments of a Get/Set call; on success *offset is the first value reference of
 * the type. */
static int check_access(Instance *inst, const char *function, ValueType type, int setting, const fmi2ValueReference vr[],
                        size_t nvr, const void *values, size_t *offset) {
    if (nvr && (!vr || !values)) {
        LOG_ERROR(inst, "%s: vr or value array is NULL with nvr = %zu", function, nvr);
        return -1;
    }
    size_t count;
    type_range(inst, type, offset, &count);
    unsigned bit = inst->state == S_INSTANTIATED ? PYFMU_SET_INSTANTIATED
                   : inst->state == S_INITIALIZATION ? PYFMU_SET_INITIALIZATION : PYFMU_SET_STEP;
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] < *offset || vr[i] >= *offset + count) {
            LOG_ERROR(inst, "%s: unknown value reference %u (this FMU's %s variables have value references %zu..%zu)",
                      function, vr[i], TYPE_NAMES[type], *offset, *offset + count - (count > 0));
            return -1;
        }
        if (setting && !(inst->settable[vr[i]] & bit)) {
            LOG_ERROR(inst, "%s: variable '%s' (value reference %u) cannot be set in state %s "
                      "(FMI: before initialisation only start-valued variables, during it exact ones and inputs, "
                      "while stepping inputs and tunable parameters)", function, variable_name(inst, vr[i]), vr[i],
                      instance_state_name(inst, inst->state));
            return -1;
        }
    }
    return 0;
}

/* The host gets copies it may keep until the next fmi2GetString, as FMI 2.0 requires. */
static fmi2Status get_strings(Instance *inst, const fmi2ValueReference vr[], size_t nvr, size_t offset,
                              fmi2String value[], fmi2Status status) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    for (size_t i = 0; i < nvr; ++i) {
        PyObject *text = py.PyDict_GetItem(inst->namespace, inst->keys[vr[i]]);
        const char *utf8 = text ? py.PyUnicode_AsUTF8(text) : NULL;
        char *copy = utf8 ? strdup(utf8) : NULL;
        if (!copy) {
            status = bad_value(inst, vr[i], text, "a str");
            break;
        }
        size_t index = vr[i] - offset;
        free(inst->string_cache[index]);
        inst->string_cache[index] = copy;
        value[i] = copy;
    }
    py.PyGILState_Release(gil);
    return settle(inst, status);
}

/* Unlike the buffered types, written straight into the __dict__: nothing to push later. */
static fmi2Status set_strings(Instance *inst, const char *function, const fmi2ValueReference vr[], size_t nvr,
                              const fmi2String value[]) {
    for (size_t i = 0; i < nvr; ++i)
        if (!value[i]) {
            LOG_ERROR(inst, "%s: value for '%s' is NULL", function, variable_name(inst, vr[i]));
            return fmi2Error;
        }
    if (nvr == 0) return fmi2OK;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr && status == fmi2OK; ++i) {
        PyObject *text = py.PyUnicode_FromString(value[i]);
        if (!text) {
            py.PyErr_Clear();
            LOG_ERROR(inst, "%s: the value for '%s' is not valid UTF-8", function, variable_name(inst, vr[i]));
            status = fmi2Error;
        } else if (py.PyDict_SetItem(inst->namespace, inst->keys[vr[i]], text)) {
            log_python_exception(inst, fmi2Error, function);
            status = fmi2Error;
        } else {
            mark_host_set(inst, vr[i]);
            inst->evaluated = 0; /* Model Exchange: the derivatives follow what the host sets */
        }
        decref(text);
    }
    py.PyGILState_Release(gil);
    return status;
}

fmi2Status get_values(Instance *inst, const char *function, ValueType type, const fmi2ValueReference vr[], size_t nvr,
                      void *values) {
    size_t offset;
    if (check_access(inst, function, type, 0, vr, nvr, values, &offset)) return fmi2Error;
    /* in initialisation mode what the host reads may depend on what it just set, in Model Exchange on the
     * states and time too */
    fmi2Status status = refresh_values(inst);
    if (status > fmi2Warning) return status;
    if (type == T_STRING) return nvr ? get_strings(inst, vr, nvr, offset, values, status) : status;
    for (size_t i = 0; i < nvr; ++i) {
        size_t index = vr[i] - offset;
        switch (type) {
        case T_REAL: ((fmi2Real *)values)[i] = inst->reals[index]; break;
        case T_INTEGER: ((fmi2Integer *)values)[i] = inst->integers[index]; break;
        case T_BOOLEAN: ((fmi2Boolean *)values)[i] = inst->booleans[index] ? fmi2True : fmi2False; break;
        case T_STRING: break; /* above */
        }
    }
    return status;
}

/* An Enumeration takes only the values of its items, 1..N (FMI 2.0): checked before anything is written. */
static int check_enumerations(Instance *inst, const char *function, const fmi2ValueReference vr[], size_t nvr,
                              const fmi2Integer values[], size_t offset) {
    for (size_t i = 0; i < nvr; ++i) {
        int count = inst->enum_count[vr[i] - offset];
        if (count && (values[i] < 1 || values[i] > count)) {
            LOG_ERROR(inst, "%s: %d is not a value of the Enumeration %s, the type of '%s' (value reference %u); "
                      "nothing was set", function, (int)values[i], inst->enum_text[vr[i] - offset],
                      variable_name(inst, vr[i]), vr[i]);
            return -1;
        }
    }
    return 0;
}

fmi2Status set_values(Instance *inst, const char *function, ValueType type, const fmi2ValueReference vr[], size_t nvr,
                      const void *values) {
    size_t offset;
    if (check_access(inst, function, type, 1, vr, nvr, values, &offset)) return fmi2Error;
    if (type == T_INTEGER && check_enumerations(inst, function, vr, nvr, values, offset)) return fmi2Error;
    fmi2Status status = type == T_STRING ? set_strings(inst, function, vr, nvr, values) : fmi2OK;
    for (size_t i = 0; type != T_STRING && i < nvr; ++i) {
        size_t index = vr[i] - offset;
        switch (type) {
        case T_REAL: inst->reals[index] = ((const fmi2Real *)values)[i]; break;
        case T_INTEGER: inst->integers[index] = ((const fmi2Integer *)values)[i]; break;
        case T_BOOLEAN: inst->booleans[index] = ((const fmi2Boolean *)values)[i] != fmi2False; break;
        case T_STRING: break; /* above */
        }
        mark_changed(inst, vr[i]);
        mark_host_set(inst, vr[i]);
    }
    /* setup() reruns before the next Get or the end of initialisation */
    if (status <= fmi2Warning && nvr && inst->state == S_INITIALIZATION) inst->dirty = 1;
    return status;
}
