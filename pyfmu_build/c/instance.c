/*
 * instance.c - one FMU instance: logging, calls into the Python runtime, pushing and pulling the
 * value buffers (instance.h says why they exist), creating and releasing the Python side.
 */
#include "instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "continuous.h"
#include "python_api.h"

/* ------------------------------------------------------------------ logging */

/* the order of the bits in Instance.categories; the modelDescription's LogCategories */
static const char *const CATEGORY_NAMES[CATEGORY_COUNT] = {"logInfo", "logStatusWarning", "logStatusDiscard",
                                                           "logStatusError", "logStatusFatal"};

unsigned category_bit(const char *category) {
    for (int i = 0; i < CATEGORY_COUNT; ++i)
        if (strcmp(category, CATEGORY_NAMES[i]) == 0) return 1u << i;
    return 0;
}

fmi2Status set_debug_logging(Instance *inst, const char *function, int logging_on, size_t n,
                             const char *const categories[]) {
    if (n > 0 && !categories) {
        LOG_ERROR(inst, "%s: categories is NULL but nCategories is %zu", function, n);
        return fmi2Error;
    }
    unsigned mask = 0;
    for (size_t i = 0; i < n; ++i) {
        unsigned bit = categories[i] ? category_bit(categories[i]) : 0;
        if (!bit) {
            LOG_ERROR(inst, "%s: unknown log category '%s' (known: logInfo, logStatusWarning, logStatusDiscard, "
                      "logStatusError, logStatusFatal)", function, categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
        mask |= bit;
    }
    inst->logging_on = logging_on;
    inst->categories = n ? mask : ALL_CATEGORIES;
    return fmi2OK;
}

void log_message(const Instance *inst, fmi2Status status, const char *category, const char *format, ...) {
    if (status == fmi2OK && !(inst && inst->logging_on && (inst->categories & category_bit(category)))) return;
    char stack_text[1024];
    va_list args;
    va_start(args, format);
    int needed = vsnprintf(stack_text, sizeof stack_text, format, args);
    va_end(args);
    char *text = stack_text;
    if (needed >= (int)sizeof stack_text) {
        text = malloc((size_t)needed + 1);
        if (!text) text = stack_text;
        else {
            va_start(args, format);
            vsnprintf(text, (size_t)needed + 1, format, args);
            va_end(args);
        }
    }
    if (inst && inst->log_message3)
        inst->log_message3(inst->environment3, (fmi3Status)status, category, text);
    else if (inst && inst->callbacks.logger)
        inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->name, status, category, "%s", text);
    else
        fprintf(stderr, "[pyfmu %s] %s: %s\n", inst && inst->name ? inst->name : "?", category, text);
    if (text != stack_text) free(text);
}

const char *instance_state_name(const Instance *inst, int state) {
    if (inst->fmi_version == 3 && state == S_STEP_COMPLETE) return "StepMode";
    if (inst->fmi_version == 3 && state == S_STEP_FAILED) return "StepDiscarded";
    return state_name(state);
}

const char *state_name(int state) {
    switch (state) {
    case S_INSTANTIATED: return "Instantiated";
    case S_INITIALIZATION: return "InitializationMode";
    case S_STEP_COMPLETE: return "StepComplete";
    case S_STEP_FAILED: return "StepFailed";
    case S_TERMINATED: return "Terminated";
    case S_ERROR: return "Error";
    case S_FATAL: return "Fatal";
    case S_EVENT_MODE: return "EventMode";
    case S_CONTINUOUS_TIME: return "ContinuousTimeMode";
    default: return "unknown";
    }
}

const char *variable_name(const Instance *inst, fmi2ValueReference vr) {
    return inst->names && vr < inst->n_names ? inst->names[vr] : "?";
}

void deliver_interrupt(Instance *inst) {
    if (!inst->interrupted) return;
    inst->interrupted = 0;
    /* as if SIGINT arrived now: a Python host's main thread raises KeyboardInterrupt at its next
     * bytecode, right after this FMI call returns; where Python handles no SIGINT (our own
     * interpreter in a C host) it does nothing. Safe without the GIL. */
    py.PyErr_SetInterrupt();
}

fmi2Status settle(Instance *inst, fmi2Status status) {
    if (status == fmi2Fatal) inst->state = S_FATAL;
    else if (status == fmi2Error) inst->state = S_ERROR;
    deliver_interrupt(inst);
    return status;
}

/* A new reference to the one-line text of an exception that asks for it (an attribute pyfmu_brief
 * that is true, as the bootstrap's ImportError has), else NULL. With the GIL. */
static PyObject *brief_text(PyObject *value) {
    if (!value) return NULL;
    PyObject *flag = py.PyObject_GetAttrString(value, "pyfmu_brief");
    int brief = flag ? py.PyObject_IsTrue(flag) : 0;
    decref(flag);
    py.PyErr_Clear();
    PyObject *text = brief == 1 ? py.PyObject_Str(value) : NULL;
    if (!text) py.PyErr_Clear();
    return text;
}

fmi2Status log_python_exception(Instance *inst, fmi2Status status, const char *what) {
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    py.PyErr_Fetch(&type, &value, &tb);
    py.PyErr_NormalizeException(&type, &value, &tb);
    if (type && py.exc_keyboard_interrupt && py.PyErr_GivenExceptionMatches(type, *py.exc_keyboard_interrupt)) {
        /* Ctrl-C in a Python host reached Python code of ours outside the runtime's handlers: the call
         * did not complete, nothing is broken, and the host gets its interrupt back (deliver_interrupt) */
        log_message(inst, fmi2Error, "logStatusError", "%s: interrupted (KeyboardInterrupt); the call did not complete",
                    what);
        inst->interrupted = 1;
        decref(type), decref(value), decref(tb);
        return fmi2Error;
    }
    PyObject *brief = brief_text(value);
    const char *text = brief ? py.PyUnicode_AsUTF8(brief) : NULL;
    if (text) {
        log_message(inst, status, status == fmi2Fatal ? "logStatusFatal" : "logStatusError", "%s failed: %s", what, text);
        decref(brief), decref(type), decref(value), decref(tb);
        return status;
    }
    py.PyErr_Clear();
    decref(brief);
    PyObject *joined = NULL, *lines = NULL;
    PyObject *module = py.PyImport_ImportModule("traceback");
    PyObject *format = module ? py.PyObject_GetAttrString(module, "format_exception") : NULL;
    PyObject *args = format ? py.Py_BuildValue("(OOO)", type ? type : py.none, value ? value : py.none, tb ? tb : py.none) : NULL;
    if (args) lines = py.PyObject_CallObject(format, args);
    PyObject *empty = lines ? py.PyUnicode_FromString("") : NULL;
    if (empty) joined = py.PyUnicode_Join(empty, lines);
    if (joined) text = py.PyUnicode_AsUTF8(joined);
    if (!text) py.PyErr_Clear();
    log_message(inst, status, status == fmi2Fatal ? "logStatusFatal" : "logStatusError", "%s failed:\n%s", what,
                text ? text : "(the Python exception could not be formatted)");
    decref(joined), decref(empty), decref(lines), decref(args), decref(format), decref(module);
    decref(type), decref(value), decref(tb);
    return status;
}

fmi2Status consume_messages(Instance *inst, PyObject *result, const char *what) {
    if (!result) return log_python_exception(inst, fmi2Fatal, what);
    if (result == py.none) {
        decref(result);
        return fmi2OK;
    }
    fmi2Status worst = fmi2OK;
    Py_ssize_t count = py.PyList_Size(result);
    if (count < 0) {
        py.PyErr_Clear();
        LOG_ERROR(inst, "%s: the runtime returned a malformed result", what);
        worst = fmi2Fatal;
    }
    for (Py_ssize_t i = 0; i < count; ++i) {
        PyObject *item = py.PyList_GetItem(result, i);
        long status = py.PyLong_AsLong(py.PyTuple_GetItem(item, 0));
        const char *category = py.PyUnicode_AsUTF8(py.PyTuple_GetItem(item, 1));
        const char *message = py.PyUnicode_AsUTF8(py.PyTuple_GetItem(item, 2));
        if (status < 0 || status > fmi2Fatal || !category || !message) {
            py.PyErr_Clear();
            status = fmi2Fatal, category = "logStatusFatal", message = "malformed runtime message";
        } else if (strcmp(category, "interrupted") == 0) {
            /* the runtime caught a KeyboardInterrupt (runtime.INTERRUPTED): an error to log, an
             * interrupt to give back to the host once this FMI call has logged everything */
            inst->interrupted = 1;
            category = "logStatusError";
        }
        log_message(inst, (fmi2Status)status, category, "%s", message);
        if (status > worst) worst = (fmi2Status)status;
    }
    decref(result);
    return worst;
}

/* ------------------------------------------------------------------ the value buffers and the slave's __dict__ */

static size_t variable_count(const Instance *inst) {
    return inst->n_reals + inst->n_integers + inst->n_booleans + inst->n_strings;
}

/* Pass the value references the host set before the end of initialisation since the last call to
 * runtime.record_set_by_host. With the GIL. */
static fmi2Status push_host_set(Instance *inst) {
    size_t count = inst->n_host_set;
    inst->n_host_set = 0;
    for (size_t i = 0; i < count; ++i) inst->is_host_set[inst->host_set[i]] = 0;
    PyObject *references = py.PyTuple_New((Py_ssize_t)count);
    for (size_t i = 0; references && i < count; ++i) {
        PyObject *number = py.PyLong_FromLong((long)inst->host_set[i]);
        if (!number || py.PyTuple_SetItem(references, (Py_ssize_t)i, number)) { /* SetItem steals number */
            decref(references);
            references = NULL;
        }
    }
    PyObject *callable = references ? py.PyObject_GetAttrString(inst->runtime, "record_set_by_host") : NULL;
    PyObject *arguments = callable ? py.Py_BuildValue("(O)", references) : NULL;
    PyObject *result = arguments ? py.PyObject_CallObject(callable, arguments) : NULL;
    decref(arguments), decref(callable), decref(references);
    return consume_messages(inst, result, "record_set_by_host");
}

/* A new reference to what the slave sees of Integer buffer index: the number, or an Enumeration's item
 * name (the buffer holds 1..N: fmi2SetInteger and pull_value refuse anything else). With the GIL. */
static PyObject *integer_object(Instance *inst, size_t index) {
    int number = inst->integers[index];
    if (!inst->enum_count[index]) return py.PyLong_FromLong(number);
    PyObject *item = number >= 1 && number <= inst->enum_count[index]
                         ? py.PyTuple_GetItem(inst->enum_items[index], (Py_ssize_t)number - 1) /* borrowed */
                         : NULL;
    if (item) py.Py_IncRef(item);
    return item;
}

/* Write the values the host set since the last call into the slave's __dict__ (and report what it
 * set before the end of initialisation). With the GIL. */
static fmi2Status push_values(Instance *inst) {
    fmi2Status status = inst->n_host_set ? push_host_set(inst) : fmi2OK;
    for (size_t i = 0; i < inst->n_changed; ++i) {
        fmi2ValueReference vr = inst->changed[i];
        inst->is_changed[vr] = 0;
        if (status != fmi2OK) continue;
        PyObject *value;
        if (vr < inst->n_reals) value = py.PyFloat_FromDouble(inst->reals[vr]);
        else if (vr < inst->n_reals + inst->n_integers) value = integer_object(inst, vr - inst->n_reals);
        else value = py.PyBool_FromLong(inst->booleans[vr - inst->n_reals - inst->n_integers]);
        if (!value || py.PyDict_SetItem(inst->namespace, inst->keys[vr], value)) {
            log_python_exception(inst, fmi2Error, "passing a value to the slave");
            status = fmi2Error;
        }
        decref(value);
    }
    inst->n_changed = 0;
    return status;
}

void mark_changed(Instance *inst, fmi2ValueReference vr) {
    inst->evaluated = 0; /* Model Exchange: the derivatives follow what the host sets */
    if (!inst->is_changed[vr]) {
        inst->is_changed[vr] = 1;
        inst->changed[inst->n_changed++] = vr;
    }
}

void mark_host_set(Instance *inst, fmi2ValueReference vr) {
    if ((inst->state & (S_INSTANTIATED | S_INITIALIZATION)) && !inst->is_host_set[vr]) {
        inst->is_host_set[vr] = 1;
        inst->host_set[inst->n_host_set++] = vr;
    }
}

fmi2Status bad_value(Instance *inst, fmi2ValueReference vr, PyObject *value, const char *expected) {
    py.PyErr_Clear();
    PyObject *repr = value ? py.PyObject_Repr(value) : NULL;
    const char *text = repr ? py.PyUnicode_AsUTF8(repr) : NULL;
    if (!text) py.PyErr_Clear();
    LOG_ERROR(inst, "the slave's variable '%s' %s%s, not %s", inst->names[vr], value ? "holds " : "was deleted",
              value ? (text ? text : "(unprintable)") : "", expected);
    decref(repr);
    return fmi2Error;
}

/* bad_value for the Enumeration at Integer buffer index. With the GIL. */
static fmi2Status bad_item(Instance *inst, size_t vr, PyObject *value, size_t index) {
    const char *text = inst->enum_text[index];
    size_t length = strlen(text) + 64;
    char *expected = malloc(length);
    if (!expected) return bad_value(inst, (fmi2ValueReference)vr, value, "an item name of its Enumeration");
    snprintf(expected, length, "an item name of the Enumeration %s", text);
    fmi2Status status = bad_value(inst, (fmi2ValueReference)vr, value, expected);
    free(expected);
    return status;
}

/* Read the Real, Integer or Boolean variable vr back from the slave's __dict__; *differs tells
 * whether that changed the buffered value. With the GIL. */
static fmi2Status pull_value(Instance *inst, size_t vr, int *differs) {
    PyObject *value = py.PyDict_GetItem(inst->namespace, inst->keys[vr]);
    if (vr < inst->n_reals) {
        double number = value ? py.PyFloat_AsDouble(value) : -1.0;
        if (!value || (number == -1.0 && py.PyErr_Occurred())) return bad_value(inst, (fmi2ValueReference)vr, value, "a number");
        *differs = memcmp(&inst->reals[vr], &number, sizeof number) != 0;
        inst->reals[vr] = number;
    } else if (vr < inst->n_reals + inst->n_integers && inst->enum_count[vr - inst->n_reals]) {
        size_t index = vr - inst->n_reals;
        /* the item's value; PyDict_GetItem suppresses the error of an unhashable value */
        PyObject *found = value ? py.PyDict_GetItem(inst->enum_values[index], value) : NULL;
        long number = found ? py.PyLong_AsLong(found) : -1;
        if (number < 1 || number > inst->enum_count[index]) return bad_item(inst, vr, value, index);
        *differs = inst->integers[index] != (int)number;
        inst->integers[index] = (int)number;
    } else if (vr < inst->n_reals + inst->n_integers) {
        long number = value ? py.PyLong_AsLong(value) : -1;
        if (!value || (number == -1 && py.PyErr_Occurred()) || number < INT32_MIN || number > INT32_MAX)
            return bad_value(inst, (fmi2ValueReference)vr, value, "a 32-bit integer");
        *differs = inst->integers[vr - inst->n_reals] != (int)number;
        inst->integers[vr - inst->n_reals] = (int)number;
    } else {
        int truth = value ? py.PyObject_IsTrue(value) : -1;
        if (truth < 0) return bad_value(inst, (fmi2ValueReference)vr, value, "a truth value");
        *differs = inst->booleans[vr - inst->n_reals - inst->n_integers] != truth;
        inst->booleans[vr - inst->n_reals - inst->n_integers] = truth;
    }
    return fmi2OK;
}

fmi2Status pull_values(Instance *inst, const char *checking) {
    size_t count = inst->n_reals + inst->n_integers + inst->n_booleans;
    fmi2Status worst = fmi2OK;
    for (size_t vr = 0; vr < count; ++vr) {
        int differs = 0;
        fmi2Status status = pull_value(inst, vr, &differs);
        if (status != fmi2OK) return status;
        if (checking && differs && !inst->step_written[vr]) {
            log_message(inst, fmi2Warning, "logStatusWarning",
                        "%s: the slave assigned '%s' (value reference %zu), a parameter, input or constant, while "
                        "stepping; FMI 2.0 lets only the host change those then, and fmi2DoStep reads back only "
                        "outputs, locals and calculated parameters, so the host saw its own value until now",
                        checking, variable_name(inst, (fmi2ValueReference)vr), vr);
            worst = fmi2Warning;
        }
    }
    return worst;
}

/* Read back the n value references of pull (what a step or derivatives() may have changed: parameters and
 * inputs are the host's then, and skipping them is most of the copying for a slave with many parameters).
 * With the GIL. */
static fmi2Status pull_listed_values(Instance *inst, const fmi2ValueReference *pull, size_t n, const char *what) {
    int differs;
    for (size_t i = 0; i < n; ++i) {
        fmi2Status status = pull_value(inst, pull[i], &differs);
        if (status != fmi2OK) return status;
        /* the host reads these right after the call: a NaN or an infinity never leaves with fmi2OK */
        if (pull[i] < inst->n_reals && !isfinite(inst->reals[pull[i]])) {
            LOG_ERROR(inst, "the slave's %s gave its variable '%s' (value reference %u) the value %.17g; a variable "
                      "computed by the slave must be finite, so the call is an error", what,
                      variable_name(inst, pull[i]), pull[i], inst->reals[pull[i]]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* ------------------------------------------------------------------ calls into the runtime */

fmi2Status call_runtime(Instance *inst, const char *method, PyObject *arguments, const char *checking) {
    fmi2Status status = push_values(inst);
    if (status > fmi2Warning) {
        decref(arguments);
        return status;
    }
    PyObject *callable = arguments ? py.PyObject_GetAttrString(inst->runtime, method) : NULL;
    PyObject *result = callable ? py.PyObject_CallObject(callable, arguments) : NULL;
    decref(arguments), decref(callable);
    status = consume_messages(inst, result, method);
    fmi2Status pulled = pull_values(inst, checking);
    inst->evaluated = 0; /* Model Exchange: setup, a restored state, ... may change what the derivatives depend on */
    return pulled > status ? pulled : status;
}

fmi2Status call_runtime_value(Instance *inst, const char *method, PyObject *arguments, PyObject **value) {
    *value = NULL;
    fmi2Status pushed = push_values(inst);
    if (pushed > fmi2Warning) {
        decref(arguments);
        return pushed;
    }
    PyObject *callable = arguments ? py.PyObject_GetAttrString(inst->runtime, method) : NULL;
    PyObject *result = callable ? py.PyObject_CallObject(callable, arguments) : NULL;
    decref(arguments), decref(callable);
    if (!result) return consume_messages(inst, NULL, method);
    PyObject *messages = py.PyTuple_GetItem(result, 0), *item = py.PyTuple_GetItem(result, 1);
    if (!messages || !item) {
        decref(result);
        return consume_messages(inst, NULL, method);
    }
    py.Py_IncRef(messages);
    fmi2Status status = consume_messages(inst, messages, method);
    if (item != py.none) {
        py.Py_IncRef(item);
        *value = item;
    } else if (status < fmi2Error) {
        LOG_ERROR(inst, "%s returned no value", method);
        status = fmi2Error;
    }
    decref(result);
    return status;
}

fmi2Status refresh_initial_values(Instance *inst) {
    if (inst->state != S_INITIALIZATION || !inst->dirty) return fmi2OK;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = call_runtime(inst, "setup", py.Py_BuildValue("(d)", inst->start_time), NULL);
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) inst->dirty = 0;
    return settle(inst, status);
}

/* Not call_runtime: a step (and in Model Exchange an evaluation of the derivatives) is the hot path, so the
 * runtime's method is looked up once (attach_slave) and only the n value references of pull are read back.
 * arguments is a Py_BuildValue format of the two doubles a and b (b unused by "(d)"). */
static fmi2Status call_hot(Instance *inst, PyObject *method, const char *what, const char *arguments, double a,
                           double b, const fmi2ValueReference *pull, size_t n) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = push_values(inst);
    if (status <= fmi2Warning) {
        PyObject *tuple = py.Py_BuildValue(arguments, a, b);
        PyObject *result = tuple ? py.PyObject_CallObject(method, tuple) : NULL;
        decref(tuple);
        status = consume_messages(inst, result, what);
        fmi2Status pulled = pull_listed_values(inst, pull, n, what);
        if (pulled > status) status = pulled;
    }
    py.PyGILState_Release(gil);
    return status;
}

fmi2Status step_slave(Instance *inst, double t, double h) {
    return call_hot(inst, inst->step, "step", "(dd)", t, h, inst->step_pull, inst->n_step_pull);
}

fmi2Status evaluate_slave(Instance *inst) {
    return call_hot(inst, inst->derivatives, "derivatives", "(d)", inst->time, 0.0, inst->evaluate_pull,
                    inst->n_evaluate_pull);
}

fmi2Status reset_slave(Instance *inst) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    inst->n_changed = 0; /* the host's changes die with the old slave object, and the record of them */
    memset(inst->is_changed, 0, variable_count(inst));
    inst->n_host_set = 0;
    memset(inst->is_host_set, 0, variable_count(inst));
    PyObject *callable = py.PyObject_GetAttrString(inst->runtime, "reset");
    fmi2Status status = consume_messages(inst, callable ? py.PyObject_CallObject(callable, NULL) : NULL, "reset");
    decref(callable);
    if (status <= fmi2Warning) {
        /* a fresh slave object: a fresh __dict__ */
        decref(inst->namespace);
        inst->namespace = py.PyObject_GetAttrString(inst->runtime, "namespace");
        fmi2Status pulled = inst->namespace ? pull_values(inst, NULL) : consume_messages(inst, NULL, "reset");
        if (pulled > fmi2Warning) status = fmi2Fatal;
    }
    py.PyGILState_Release(gil);
    return status;
}

/* ------------------------------------------------------------------ the life-cycle entry points' bodies */

fmi2Status set_experiment(Instance *inst, const char *function, double start_time, int stop_time_defined,
                          double stop_time) {
    if (!isfinite(start_time)) {
        LOG_ERROR(inst, "%s: startTime must be finite, got %.17g", function, start_time);
        return fmi2Error;
    }
    if (stop_time_defined && !(stop_time >= start_time)) {
        LOG_ERROR(inst, "%s: stopTime %.17g is before startTime %.17g", function, stop_time, start_time);
        return fmi2Error;
    }
    inst->start_time = inst->time = inst->last_successful_time = start_time;
    return fmi2OK;
}

fmi2Status terminate_instance(Instance *inst, const char *function) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = call_runtime(inst, "terminate", py.PyTuple_New(0), function);
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) inst->state = S_TERMINATED;
    return settle(inst, status);
}

fmi2Status reset_instance(Instance *inst) {
    fmi2Status status = reset_slave(inst);
    if (status <= fmi2Warning) {
        inst->state = S_INSTANTIATED;
        inst->start_time = inst->time = inst->last_successful_time = 0.0;
        inst->terminate_requested = 0;
        inst->dirty = 0;
    }
    return settle(inst, status);
}

fmi2Status do_step(Instance *inst, const char *function, double t, double h,
                   fmi2Status (*advance)(Instance *inst, double t, double h)) {
    if (!(h > 0.0 && isfinite(h))) {
        LOG_ERROR(inst, "%s: communicationStepSize must be positive and finite, got %.17g", function, h);
        return fmi2Error;
    }
    if (!isfinite(t)) {
        LOG_ERROR(inst, "%s: currentCommunicationPoint must be finite, got %.17g", function, t);
        return fmi2Error;
    }
    fmi2Status status = advance(inst, t, h);
    if (status <= fmi2Warning) {
        inst->time = inst->last_successful_time = t + h;
    } else if (status == fmi2Discard) {
        /* the slave refused the step: the host may read values, restore a state or terminate */
        inst->state = S_STEP_FAILED;
        inst->terminate_requested = 1;
        inst->last_successful_time = t;
    }
    return settle(inst, status);
}

/* ------------------------------------------------------------------ creation and release */

Instance *new_instance(const char *name, const fmi2CallbackFunctions *callbacks, int logging_on) {
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->magic = PYFMU_MAGIC;
    inst->callbacks = *callbacks;
    inst->logging_on = logging_on;
    inst->categories = ALL_CATEGORIES;
    inst->state = S_INSTANTIATED;
    inst->name = strdup(name ? name : "");
    if (!inst->name) {
        free(inst);
        return NULL;
    }
    return inst;
}

/* With the GIL. */
static void release_python_side(Instance *inst) {
    for (size_t i = 0; i < inst->n_integers; ++i) {
        if (inst->enum_items) decref(inst->enum_items[i]);
        if (inst->enum_values) decref(inst->enum_values[i]);
    }
    free(inst->enum_items), free(inst->enum_values);
    inst->enum_items = inst->enum_values = NULL;
    if (inst->keys) {
        for (size_t i = 0; i < variable_count(inst); ++i) decref(inst->keys[i]);
        free(inst->keys);
        inst->keys = NULL;
    }
    decref(inst->step), decref(inst->setup), decref(inst->namespace), decref(inst->runtime), decref(inst->derivatives);
    inst->runtime = inst->step = inst->setup = inst->namespace = inst->derivatives = NULL;
}

static void free_instance_memory(Instance *inst) {
    if (inst->string_cache) {
        for (size_t i = 0; i < inst->n_strings; ++i) free(inst->string_cache[i]);
        free(inst->string_cache);
    }
    if (inst->enum_text) {
        for (size_t i = 0; i < inst->n_integers; ++i) free(inst->enum_text[i]);
        free(inst->enum_text);
    }
    free(inst->enum_count);
    free(inst->settable);
    free(inst->step_pull), free(inst->step_written);
    free(inst->reals), free(inst->integers), free(inst->booleans), free(inst->changed), free(inst->is_changed);
    free(inst->host_set), free(inst->is_host_set);
    free(inst->state_vr), free(inst->derivative_vr), free(inst->evaluate_pull);
    if (inst->names) free(inst->names[0]);
    free(inst->names);
    free(inst->name);
    inst->magic = 0;
    free(inst);
}

void free_instance(Instance *inst) {
    if (inst->runtime && python_usable()) {
        PyGILState_STATE gil = py.PyGILState_Ensure();
        if (inst->state != S_FATAL)
            call_runtime(inst, "terminate", py.PyTuple_New(0),
                         inst->fmi_version == 3 ? "fmi3FreeInstance" : "fmi2FreeInstance");
        release_python_side(inst);
        py.PyGILState_Release(gil);
    }
    int interrupted = inst->interrupted && py.ready;
    free_instance_memory(inst);
    if (interrupted) py.PyErr_SetInterrupt(); /* deliver_interrupt, for an instance that is gone */
}

/* Variable names ("\0"-separated bytes from the runtime) for error messages. With the GIL. */
static int load_names(Instance *inst) {
    PyObject *names = py.PyObject_GetAttrString(inst->runtime, "names");
    char *data = NULL;
    Py_ssize_t length = 0;
    int failed = !names || py.PyBytes_AsStringAndSize(names, &data, &length) != 0;
    size_t total = variable_count(inst);
    char *block = failed ? NULL : malloc((size_t)length + 1);
    inst->names = failed ? NULL : calloc(total + 1, sizeof(char *));
    if (block && inst->names) {
        memcpy(block, data, (size_t)length);
        block[length] = '\0';
        inst->names[0] = block;
        size_t count = 1;
        for (Py_ssize_t i = 0; i < length && count < total; ++i)
            if (block[i] == '\0') inst->names[count++] = block + i + 1;
        inst->n_names = count == total ? total : 0;
    } else {
        free(block);
        failed = 1;
    }
    decref(names);
    return failed;
}

/* The runtime's enumerations table: per Integer variable that is an Enumeration its items, their values
 * and its message text (runtime.py); None elsewhere. 0, or -1 after logging why. With the GIL. */
static int load_enumerations(Instance *inst) {
    PyObject *table = py.PyObject_GetAttrString(inst->runtime, "enumerations");
    size_t total = variable_count(inst), n = inst->n_integers + 1;
    int failed = !table || py.PyTuple_Size(table) != (Py_ssize_t)total;
    if (!failed) {
        inst->enum_count = calloc(n, sizeof(int));
        inst->enum_items = calloc(n, sizeof(PyObject *));
        inst->enum_values = calloc(n, sizeof(PyObject *));
        inst->enum_text = calloc(n, sizeof(char *));
        failed = !inst->enum_count || !inst->enum_items || !inst->enum_values || !inst->enum_text;
    }
    for (size_t vr = 0; !failed && vr < total; ++vr) {
        PyObject *entry = py.PyTuple_GetItem(table, (Py_ssize_t)vr); /* borrowed */
        if (entry == py.none) continue;
        int integer = vr >= inst->n_reals && vr < inst->n_reals + inst->n_integers;
        PyObject *items = entry && integer ? py.PyTuple_GetItem(entry, 0) : NULL;
        PyObject *values = items ? py.PyTuple_GetItem(entry, 1) : NULL;
        PyObject *text = values ? py.PyTuple_GetItem(entry, 2) : NULL;
        const char *utf8 = text ? py.PyUnicode_AsUTF8(text) : NULL;
        Py_ssize_t count = items ? py.PyTuple_Size(items) : -1;
        size_t index = vr - inst->n_reals;
        char *message = utf8 && count > 0 && count <= INT32_MAX ? strdup(utf8) : NULL;
        if (!message) {
            failed = 1;
            break;
        }
        py.Py_IncRef(items), py.Py_IncRef(values);
        inst->enum_items[index] = items, inst->enum_values[index] = values;
        inst->enum_text[index] = message;
        inst->enum_count[index] = (int)count;
    }
    if (failed && !py.PyErr_Occurred()) LOG_ERROR(inst, "the runtime's enumerations table is malformed");
    decref(table);
    return failed ? -1 : 0;
}

/* Build the Python instance: bootstrap (runpy.run_path) then runtime buffers. With the GIL. */
static int create_python_side(Instance *inst, const char *resources) {
    char bootstrap[PYFMU_TEXT + 64];
    snprintf(bootstrap, sizeof bootstrap, "%s/python/pyfmu_build/_bootstrap.py", resources);
    PyObject *runpy = py.PyImport_ImportModule("runpy");
    PyObject *run_path = runpy ? py.PyObject_GetAttrString(runpy, "run_path") : NULL;
    PyObject *args = run_path ? py.Py_BuildValue("(sOs)", bootstrap, py.none, "_pyfmu_bootstrap") : NULL;
    PyObject *namespace = args ? py.PyObject_CallObject(run_path, args) : NULL;
    decref(args), decref(run_path), decref(runpy);
    PyObject *start = namespace ? py.PyDict_GetItemString(namespace, "start") : NULL; /* borrowed */
    PyObject *start_args = start ? py.Py_BuildValue("(ss)", resources, inst->name) : NULL;
    inst->runtime = start_args ? py.PyObject_CallObject(start, start_args) : NULL;
    decref(start_args), decref(namespace);
    if (!inst->runtime) {
        if (py.PyErr_Occurred()) log_python_exception(inst, fmi2Error, "loading the slave");
        else LOG_ERROR(inst, "loading the slave failed: %s defines no start()", bootstrap);
        return -1;
    }
    inst->step = py.PyObject_GetAttrString(inst->runtime, "step");
    inst->setup = py.PyObject_GetAttrString(inst->runtime, "setup");
    inst->namespace = py.PyObject_GetAttrString(inst->runtime, "namespace");
    PyObject *keys = py.PyObject_GetAttrString(inst->runtime, "keys");
    PyObject *types = py.PyObject_GetAttrString(inst->runtime, "types");
    PyObject *settable = py.PyObject_GetAttrString(inst->runtime, "settable");
    PyObject *step_written = py.PyObject_GetAttrString(inst->runtime, "step_written");
    int failed = !inst->step || !inst->setup || !inst->namespace || !keys || !types || !settable || !step_written;
    char *type_bytes = NULL, *settable_bytes = NULL, *step_written_bytes = NULL;
    Py_ssize_t total = 0, settable_length = 0, step_written_length = 0;
    if (!failed) failed = py.PyBytes_AsStringAndSize(types, &type_bytes, &total) ||
                          py.PyBytes_AsStringAndSize(settable, &settable_bytes, &settable_length) ||
                          py.PyBytes_AsStringAndSize(step_written, &step_written_bytes, &step_written_length);
    if (!failed && (settable_length != total || step_written_length != total || py.PyTuple_Size(keys) != total)) {
        LOG_ERROR(inst, "the runtime's keys, types, settable and step_written tables differ in length");
        failed = 1;
    }
    size_t *counts[] = {&inst->n_reals, &inst->n_integers, &inst->n_booleans, &inst->n_strings};
    for (Py_ssize_t i = 0; !failed && i < total; ++i) {
        int type = type_bytes[i];
        /* the buffers rely on the order Real, Integer, Boolean, String (instance.h) */
        if (type < 0 || type > 3 || (i > 0 && type < type_bytes[i - 1])) {
            LOG_ERROR(inst, "the runtime's type table is not ordered Real, Integer, Boolean, String");
            failed = 1;
        } else {
            ++*counts[type];
        }
    }
    if (!failed) {
        size_t n = (size_t)total ? (size_t)total : 1;
        inst->keys = calloc(n, sizeof(PyObject *));
        inst->settable = malloc(n);
        inst->is_changed = calloc(n, 1);
        inst->changed = calloc(n, sizeof(fmi2ValueReference));
        inst->is_host_set = calloc(n, 1);
        inst->host_set = calloc(n, sizeof(fmi2ValueReference));
        inst->step_pull = calloc(n, sizeof(fmi2ValueReference));
        inst->step_written = calloc(n, 1);
        inst->reals = calloc(inst->n_reals + 1, sizeof(double));
        inst->integers = calloc(inst->n_integers + 1, sizeof(int));
        inst->booleans = calloc(inst->n_booleans + 1, sizeof(int));
        inst->string_cache = calloc(inst->n_strings + 1, sizeof(char *));
        failed = !inst->keys || !inst->settable || !inst->is_changed || !inst->changed || !inst->is_host_set ||
                 !inst->host_set || !inst->step_pull || !inst->step_written || !inst->reals ||
                 !inst->integers || !inst->booleans || !inst->string_cache;
        if (failed) LOG_ERROR(inst, "fmi2Instantiate: out of memory");
    }
    for (Py_ssize_t i = 0; !failed && i < total; ++i) {
        inst->keys[i] = py.PyTuple_GetItem(keys, i);
        if (inst->keys[i]) py.Py_IncRef(inst->keys[i]);
        else failed = 1;
    }
    if (!failed) {
        memcpy(inst->settable, settable_bytes, (size_t)total);
        size_t buffered = inst->n_reals + inst->n_integers + inst->n_booleans; /* Strings stay in the __dict__ */
        for (size_t vr = 0; vr < buffered; ++vr)
            if ((inst->step_written[vr] = step_written_bytes[vr] != 0)) inst->step_pull[inst->n_step_pull++] = (fmi2ValueReference)vr;
    }
    decref(keys), decref(types), decref(settable), decref(step_written);
    if (!failed) failed = load_continuous_states(inst);
    if (!failed) failed = load_names(inst);
    if (!failed) failed = load_enumerations(inst);
    if (!failed) {
        PyObject *capable = py.PyObject_GetAttrString(inst->runtime, "can_get_and_set_state");
        failed = !capable;
        if (capable) inst->can_get_and_set_state = py.PyObject_IsTrue(capable) == 1;
        decref(capable);
    }
    if (failed) {
        if (py.PyErr_Occurred()) log_python_exception(inst, fmi2Error, "attaching the slave");
        return -1;
    }
    return pull_values(inst, NULL) <= fmi2Warning ? 0 : -1;
}

int load_fmu(Instance *inst, const char *function, const char *resources, const char *token, const char *token_name) {
    Record rec;
    char error[2 * PYFMU_TEXT];
    if (read_record(resources, &rec, error, sizeof error)) {
        LOG_ERROR(inst, "%s: %s", function, error);
        return -1;
    }
    if (!token || strcmp(token, rec.guid) != 0) {
        LOG_ERROR(inst, "%s: wrong %s '%s'; this FMU is %s", function, token_name, token ? token : "(null)", rec.guid);
        return -1;
    }
    if (ensure_python(&rec, error, sizeof error)) {
        LOG_ERROR(inst, "%s: %s", function, error);
        return -1;
    }
    return attach_slave(inst, resources);
}

Instance *entered_instance(void *pointer, const char *function, int allowed_states) {
    Instance *inst = (Instance *)pointer;
    if (!inst || inst->magic != PYFMU_MAGIC) {
        /* not an instance, so no logger */
        fprintf(stderr, "[pyfmu] %s called with an invalid instance pointer\n", function);
        return NULL;
    }
    if (!(inst->state & allowed_states)) {
        LOG_ERROR(inst, "%s is not allowed in state %s", function, instance_state_name(inst, inst->state));
        return NULL;
    }
    return inst;
}

int attach_slave(Instance *inst, const char *resources) {
    PyGILState_STATE gil = py.PyGILState_Ensure();
    int failed = create_python_side(inst, resources);
    if (failed) release_python_side(inst);
    py.PyGILState_Release(gil);
    return failed;
}
