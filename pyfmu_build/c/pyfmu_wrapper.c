/*
 * pyfmu_wrapper.c - FMI 2.0 co-simulation interface in front of a Python slave (pyfmu_build).
 *
 * One copy of this file is compiled into every FMU binary; everything FMU-specific lives in
 * resources/ (pyfmu_record.txt and the Python code). Design points:
 *
 * - No link against libpython. Every Python C-API function is called through a pointer found with
 *   dlsym: in a Python host (Python already initialised) from the global symbol scope; in a C host
 *   from the libpython recorded at build time, which this file dlopens (RTLD_GLOBAL, so extension
 *   modules such as numpy resolve against it) and initialises with the recorded home and module
 *   search paths (isolated PyConfig: no PYTHONHOME/PYTHONPATH/LD_PRELOAD needed). A host can thus
 *   load the binary with RTLD_NOW and no Python present.
 * - Python is never finalised: finalising from a library destructor while extension modules are
 *   loaded is what crashes other wrappers at exit. The interpreter simply ends with the process.
 * - Every entry into Python is bracketed by PyGILState_Ensure/Release, so any host thread may call,
 *   holding the GIL or not.
 * - Real, Integer and Boolean values live in C arrays here: fmi2Get/Set of these types never enter
 *   Python. The slave sees its variables as plain attributes: before each call into Python the
 *   values the host changed are written into the slave's __dict__, afterwards they are read back:
 *   after fmi2DoStep only those a step may change (outputs, locals, calculated parameters; the
 *   runtime's step_written table), after any other call all of them (setup, reset and state
 *   restore may change parameters too). fmi2DoStep is thus one Python call plus a few dictionary
 *   operations.
 *
 * Build: cc -std=c11 -O2 -fPIC -shared -fvisibility=hidden -Wall -Wextra
 *           -I<fmi2 headers> -I<Python include dir> pyfmu_wrapper.c -o <modelIdentifier>.so -ldl
 */
#define _GNU_SOURCE
#include <Python.h>

#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* ------------------------------------------------------------------ Python API via pointers */

#define PYFMU_PY_FUNCTIONS(X)                                                                     \
    X(Py_IsInitialized) X(Py_GetVersion) X(PyGILState_Ensure) X(PyGILState_Release)               \
    X(PyEval_SaveThread) X(PyConfig_InitIsolatedConfig) X(PyConfig_SetBytesString)                \
    X(PyWideStringList_Append) X(Py_DecodeLocale) X(PyMem_RawFree) X(Py_InitializeFromConfig)     \
    X(PyStatus_Exception) X(PyConfig_Clear) X(PyImport_ImportModule) X(PyObject_GetAttrString)    \
    X(PyObject_CallObject) X(Py_BuildValue) X(Py_IncRef) X(Py_DecRef) X(PyErr_Occurred)           \
    X(PyErr_Fetch) X(PyErr_NormalizeException) X(PyErr_Clear) X(PyObject_Str)                     \
    X(PyUnicode_AsUTF8) X(PyUnicode_FromString) X(PyLong_AsLong) X(PyLong_FromLong)               \
    X(PyTuple_New) X(PyTuple_SetItem) X(PyTuple_GetItem) X(PyTuple_Size) X(PyList_Size)           \
    X(PyList_GetItem) X(PyBytes_FromStringAndSize) X(PyBytes_AsStringAndSize) X(PyDict_GetItemString)  \
    X(PyUnicode_Join) X(PyObject_IsTrue) X(PyFloat_FromDouble) X(PyFloat_AsDouble) X(PyBool_FromLong) \
    X(PyDict_GetItem) X(PyDict_SetItem) X(PyObject_Repr)

typedef struct {
#define PYFMU_DECLARE(name) __typeof__(&name) name;
    PYFMU_PY_FUNCTIONS(PYFMU_DECLARE)
#undef PYFMU_DECLARE
    PyObject *none;             /* &_Py_NoneStruct */
    int (*is_finalizing)(void); /* _Py_IsFinalizing, optional */
    int ready;
} PythonApi;

static PythonApi py;
static pthread_mutex_t py_lock = PTHREAD_MUTEX_INITIALIZER;

/* ------------------------------------------------------------------ the interpreter record */

#define PYFMU_MAX_PATHS 32
#define PYFMU_TEXT 4096

typedef struct {
    char guid[128];
    char python_version[32];
    char libpython[PYFMU_TEXT];
    char home[PYFMU_TEXT];
    char executable[PYFMU_TEXT];
    char paths[PYFMU_MAX_PATHS][PYFMU_TEXT];
    int path_count;
} Record;

/* ------------------------------------------------------------------ instance */

enum {
    S_INSTANTIATED = 1 << 0,
    S_INITIALIZATION = 1 << 1,
    S_STEP_COMPLETE = 1 << 2,
    S_STEP_FAILED = 1 << 3,
    S_TERMINATED = 1 << 4,
    S_ERROR = 1 << 5,
    S_FATAL = 1 << 6
};
#define S_ANY_BUT_FATAL (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
#define S_READABLE (S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)

/* Settable bits, same values as pyfmu_build/variables.py SET_*. */
enum { PYFMU_SET_INSTANTIATED = 1, PYFMU_SET_INITIALIZATION = 2, PYFMU_SET_STEP = 4 };

enum { CAT_INFO = 1, CAT_WARNING = 2, CAT_DISCARD = 4, CAT_ERROR = 8, CAT_FATAL = 16 };
static const char *const CATEGORY_NAMES[] = {"logInfo", "logStatusWarning", "logStatusDiscard",
                                             "logStatusError", "logStatusFatal"};
#define CATEGORY_COUNT 5
#define PYFMU_MAGIC 0x50794d55u

typedef struct {
    unsigned magic;
    char *name;
    fmi2CallbackFunctions callbacks;
    int logging_on;
    unsigned categories;
    int state;
    double start_time, time, last_successful_time;
    int terminate_requested;
    int dirty; /* inputs/parameters changed in initialisation mode since setup() last ran */
    PyObject *runtime, *step, *setup;
    PyObject *namespace; /* the slave's __dict__ */
    PyObject **keys;     /* attribute name per value reference */
    double *reals;
    int *integers, *booleans;
    size_t n_reals, n_integers, n_booleans, n_strings;
    fmi2ValueReference *changed; /* value references the host set since the last push */
    size_t n_changed;
    unsigned char *is_changed;
    unsigned char *settable; /* per value reference */
    fmi2ValueReference *step_pull; /* Real/Integer/Boolean value references a step may change */
    size_t n_step_pull;
    unsigned char *step_written;   /* per value reference: 1 when in step_pull */
    char **string_cache;     /* last fmi2GetString results, owned here */
    char **names;            /* per value reference, for messages; one block */
    size_t n_names;
    int can_get_and_set_state;
} Instance;

typedef struct {
    unsigned magic;
    PyObject *python_state, *serialized;
    int state, terminate_requested, dirty;
    double time, last_successful_time;
} SavedState;
#define PYFMU_STATE_MAGIC 0x53544154u

/* ------------------------------------------------------------------ logging */

static void log_message(const Instance *inst, fmi2Status status, const char *category, const char *format, ...)
    __attribute__((format(printf, 4, 5)));

static unsigned category_bit(const char *category) {
    for (int i = 0; i < CATEGORY_COUNT; ++i)
        if (strcmp(category, CATEGORY_NAMES[i]) == 0) return 1u << i;
    return 0;
}

/* Warnings, discards, errors and fatals always reach the logger; info only when enabled. */
static void log_message(const Instance *inst, fmi2Status status, const char *category, const char *format, ...) {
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
    if (inst && inst->callbacks.logger)
        inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->name, status, category, "%s", text);
    else
        fprintf(stderr, "[pyfmu %s] %s: %s\n", inst && inst->name ? inst->name : "?", category, text);
    if (text != stack_text) free(text);
}

#define LOG_ERROR(inst, ...) log_message((inst), fmi2Error, "logStatusError", __VA_ARGS__)

/* ------------------------------------------------------------------ record file */

static int read_record(const char *resources, Record *rec, char *error, size_t error_size) {
    char path[PYFMU_TEXT + 64];
    snprintf(path, sizeof path, "%s/pyfmu_record.txt", resources);
    FILE *file = fopen(path, "r");
    if (!file) {
        snprintf(error, error_size, "cannot open %s (is fmuResourceLocation the FMU's resources directory?)", path);
        return -1;
    }
    memset(rec, 0, sizeof *rec);
    char line[PYFMU_TEXT + 64];
    int number = 0, status = 0;
    while (fgets(line, sizeof line, file)) {
        ++number;
        size_t length = strlen(line);
        while (length && (line[length - 1] == '\n' || line[length - 1] == '\r')) line[--length] = '\0';
        if (!length || line[0] == '#') continue;
        char *eq = strchr(line, '=');
        if (!eq) {
            snprintf(error, error_size, "%s:%d: expected key=value", path, number);
            status = -1;
            break;
        }
        *eq = '\0';
        const char *key = line, *value = eq + 1;
        char *target = NULL;
        size_t target_size = PYFMU_TEXT;
        if (strcmp(key, "guid") == 0) target = rec->guid, target_size = sizeof rec->guid;
        else if (strcmp(key, "python_version") == 0) target = rec->python_version, target_size = sizeof rec->python_version;
        else if (strcmp(key, "libpython") == 0) target = rec->libpython;
        else if (strcmp(key, "home") == 0) target = rec->home;
        else if (strcmp(key, "executable") == 0) target = rec->executable;
        else if (strcmp(key, "path") == 0) {
            if (rec->path_count == PYFMU_MAX_PATHS) {
                snprintf(error, error_size, "%s:%d: more than %d module paths", path, number, PYFMU_MAX_PATHS);
                status = -1;
                break;
            }
            target = rec->paths[rec->path_count++];
        }
        if (target) {
            if (strlen(value) >= target_size) {
                snprintf(error, error_size, "%s:%d: value of '%s' too long", path, number, key);
                status = -1;
                break;
            }
            strcpy(target, value);
        }
    }
    fclose(file);
    if (!status && (!rec->guid[0] || !rec->python_version[0])) {
        snprintf(error, error_size, "%s: missing guid or python_version", path);
        status = -1;
    }
    return status;
}

/* ------------------------------------------------------------------ starting Python */

static int resolve_api(void *handle, char *error, size_t error_size) {
#define PYFMU_RESOLVE(name)                                                                   \
    py.name = (__typeof__(&name))dlsym(handle, #name);                                        \
    if (!py.name) {                                                                           \
        snprintf(error, error_size, "the Python library lacks the symbol %s", #name);         \
        return -1;                                                                            \
    }
    PYFMU_PY_FUNCTIONS(PYFMU_RESOLVE)
#undef PYFMU_RESOLVE
    py.none = (PyObject *)dlsym(handle, "_Py_NoneStruct");
    if (!py.none) {
        snprintf(error, error_size, "the Python library lacks the symbol _Py_NoneStruct");
        return -1;
    }
    py.is_finalizing = (int (*)(void))dlsym(handle, "_Py_IsFinalizing");
    return 0;
}

static int check_version(const Record *rec, char *error, size_t error_size) {
    const char *running = py.Py_GetVersion();
    size_t n = strlen(rec->python_version);
    if (strncmp(running, rec->python_version, n) != 0 || (running[n] != '.' && running[n] != ' ' && running[n] != '+')) {
        /* Py_GetVersion() is "3.11.7 (main, May  9 2024, ...) [GCC ...]": name the release only */
        snprintf(error, error_size, "this FMU was built for Python %s but the process runs Python %.*s",
                 rec->python_version, (int)strcspn(running, " "), running);
        return -1;
    }
    return 0;
}

static int initialize_interpreter(const Record *rec, char *error, size_t error_size) {
    PyConfig config;
    py.PyConfig_InitIsolatedConfig(&config);
    PyStatus status = py.PyConfig_SetBytesString(&config, &config.home, rec->home);
    if (!py.PyStatus_Exception(status) && rec->executable[0])
        status = py.PyConfig_SetBytesString(&config, &config.executable, rec->executable);
    if (!py.PyStatus_Exception(status) && rec->executable[0])
        status = py.PyConfig_SetBytesString(&config, &config.program_name, rec->executable);
    config.module_search_paths_set = 1;
    config.install_signal_handlers = 0;
    config.parse_argv = 0;
    for (int i = 0; i < rec->path_count && !py.PyStatus_Exception(status); ++i) {
        wchar_t *wide = py.Py_DecodeLocale(rec->paths[i], NULL);
        if (!wide) {
            snprintf(error, error_size, "cannot decode the module path %s", rec->paths[i]);
            py.PyConfig_Clear(&config);
            return -1;
        }
        status = py.PyWideStringList_Append(&config.module_search_paths, wide);
        py.PyMem_RawFree(wide);
    }
    if (!py.PyStatus_Exception(status)) status = py.Py_InitializeFromConfig(&config);
    py.PyConfig_Clear(&config);
    if (py.PyStatus_Exception(status)) {
        snprintf(error, error_size, "starting Python (home %s) failed: %s%s%s", rec->home,
                 status.func ? status.func : "", status.func ? ": " : "", status.err_msg ? status.err_msg : "");
        return -1;
    }
    /* Release the GIL taken by initialisation; every entry takes it with PyGILState_Ensure. */
    py.PyEval_SaveThread();
    return 0;
}

/* Make the Python API usable: the host's interpreter if one runs, else the recorded libpython. */
static int ensure_python(const Record *rec, char *error, size_t error_size) {
    pthread_mutex_lock(&py_lock);
    int result = 0;
    if (py.ready) goto done;
    int (*host_initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (host_initialized && host_initialized()) {
        result = resolve_api(RTLD_DEFAULT, error, error_size);
        if (!result) result = check_version(rec, error, error_size);
    } else {
        if (!rec->libpython[0]) {
            snprintf(error, error_size, "no Python runs in this process and the FMU records no shared "
                                        "libpython (it was built with a Python lacking libpython.so)");
            result = -1;
            goto done;
        }
        void *handle = dlopen(rec->libpython, RTLD_NOW | RTLD_GLOBAL);
        if (!handle) {
            snprintf(error, error_size, "cannot load the Python this FMU was built with (%s): %s. Install "
                     "Python %s there or rebuild the FMU with pyfmu-build", rec->libpython, dlerror(), rec->python_version);
            result = -1;
            goto done;
        }
        result = resolve_api(handle, error, error_size);
        if (!result) result = check_version(rec, error, error_size);
        if (!result && !py.Py_IsInitialized()) result = initialize_interpreter(rec, error, error_size);
    }
    py.ready = result == 0;
done:
    pthread_mutex_unlock(&py_lock);
    return result;
}

/* ------------------------------------------------------------------ calling Python */

static void decref(PyObject *object) {
    if (object) py.Py_DecRef(object);
}

/* Log the pending Python exception (with traceback) and clear it. */
static void log_python_exception(Instance *inst, fmi2Status status, const char *what) {
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    py.PyErr_Fetch(&type, &value, &tb);
    py.PyErr_NormalizeException(&type, &value, &tb);
    const char *text = NULL;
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
}

/* Turn a runtime result (None or a list of (status, category, message)) into a status, logging it.
 * Steals the reference. */
static fmi2Status consume_messages(Instance *inst, PyObject *result, const char *what) {
    if (!result) {
        log_python_exception(inst, fmi2Fatal, what);
        return fmi2Fatal;
    }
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
        }
        log_message(inst, (fmi2Status)status, category, "%s", message);
        if (status > worst) worst = (fmi2Status)status;
    }
    decref(result);
    return worst;
}

static fmi2Status push_values(Instance *inst);
static fmi2Status pull_values(Instance *inst, const char *checking);
static const char *variable_name(const Instance *inst, fmi2ValueReference vr);
static fmi2Status pull_step_values(Instance *inst);

/* Calls runtime.<method>(*arguments) between pushing the host's values and pulling the slave's
 * (checking: see pull_values); steals the arguments tuple (NULL means "building it failed"). With the GIL. */
static fmi2Status call_runtime(Instance *inst, const char *method, PyObject *arguments, const char *checking) {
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
    return pulled > status ? pulled : status;
}

/* For runtime methods returning (messages, value): *value gets a new reference or NULL. */
static fmi2Status call_runtime_value(Instance *inst, const char *method, PyObject *argument, PyObject **value) {
    *value = NULL;
    fmi2Status pushed = push_values(inst);
    if (pushed > fmi2Warning) return pushed;
    PyObject *callable = py.PyObject_GetAttrString(inst->runtime, method);
    PyObject *arguments = callable ? (argument ? py.Py_BuildValue("(O)", argument) : py.PyTuple_New(0)) : NULL;
    PyObject *result = arguments ? py.PyObject_CallObject(callable, arguments) : NULL;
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

/* False once the host's interpreter is shutting down or gone: then no Python object is touched. */
static int python_usable(void) {
    return py.ready && py.Py_IsInitialized() && !(py.is_finalizing && py.is_finalizing());
}

/* ------------------------------------------------------------------ helpers */

static const char *state_name(int state) {
    switch (state) {
    case S_INSTANTIATED: return "Instantiated";
    case S_INITIALIZATION: return "InitializationMode";
    case S_STEP_COMPLETE: return "StepComplete";
    case S_STEP_FAILED: return "StepFailed";
    case S_TERMINATED: return "Terminated";
    case S_ERROR: return "Error";
    case S_FATAL: return "Fatal";
    default: return "unknown";
    }
}

static Instance *checked(fmi2Component c, const char *function, int allowed_states) {
    Instance *inst = (Instance *)c;
    if (!inst || inst->magic != PYFMU_MAGIC) {
        fprintf(stderr, "[pyfmu] %s called with an invalid instance pointer\n", function);
        return NULL;
    }
    if (!(inst->state & allowed_states)) {
        LOG_ERROR(inst, "%s is not allowed in state %s", function, state_name(inst->state));
        return NULL;
    }
    return inst;
}

/* Record the outcome of a call into Python: errors move to Error, fatals to Fatal. */
static fmi2Status settle(Instance *inst, fmi2Status status) {
    if (status == fmi2Fatal) inst->state = S_FATAL;
    else if (status == fmi2Error) inst->state = S_ERROR;
    return status;
}

static int decode_uri(const char *location, char *out, size_t out_size) {
    const char *path = location;
    if (strncmp(path, "file://localhost/", 17) == 0) path += 16;
    else if (strncmp(path, "file:///", 8) == 0) path += 7;
    else if (strncmp(path, "file:/", 6) == 0) path += 5;
    else if (strstr(path, "://")) return -1;
    size_t n = 0;
    for (const char *p = path; *p; ++p) {
        if (n + 1 >= out_size) return -1;
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            char *end = NULL;
            long value = strtol(hex, &end, 16);
            if (end == hex + 2) {
                out[n++] = (char)value;
                p += 2;
                continue;
            }
        }
        out[n++] = *p;
    }
    while (n > 1 && out[n - 1] == '/') --n;
    out[n] = '\0';
    return 0;
}

/* The resources directory next to this binary (binaries/linux64/x.so -> resources). */
static int resources_beside_binary(char *out, size_t out_size) {
    Dl_info info;
    if (!dladdr((void *)&resources_beside_binary, &info) || !info.dli_fname) return -1;
    char *resolved = realpath(info.dli_fname, NULL);
    if (!resolved) return -1;
    for (int up = 0; up < 3; ++up) {
        char *slash = strrchr(resolved, '/');
        if (!slash) {
            free(resolved);
            return -1;
        }
        *slash = '\0';
    }
    int written = snprintf(out, out_size, "%s/resources", resolved);
    free(resolved);
    return written > 0 && (size_t)written < out_size ? 0 : -1;
}

/* ------------------------------------------------------------------ inquiry */

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[]) {
    Instance *inst = checked(c, "fmi2SetDebugLogging", S_ANY_BUT_FATAL);
    if (!inst) return fmi2Error;
    if (nCategories > 0 && !categories) {
        LOG_ERROR(inst, "fmi2SetDebugLogging: categories is NULL but nCategories is %zu", nCategories);
        return fmi2Error;
    }
    unsigned mask = 0;
    for (size_t i = 0; i < nCategories; ++i) {
        unsigned bit = categories[i] ? category_bit(categories[i]) : 0;
        if (!bit) {
            LOG_ERROR(inst, "fmi2SetDebugLogging: unknown log category '%s' (known: logInfo, logStatusWarning, "
                      "logStatusDiscard, logStatusError, logStatusFatal)", categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
        mask |= bit;
    }
    inst->logging_on = loggingOn != fmi2False;
    inst->categories = nCategories ? mask : (1u << CATEGORY_COUNT) - 1;
    return fmi2OK;
}

/* ------------------------------------------------------------------ creation and destruction */

static size_t variable_count(const Instance *inst) {
    return inst->n_reals + inst->n_integers + inst->n_booleans + inst->n_strings;
}

static void release_python_side(Instance *inst) {
    if (inst->keys) {
        for (size_t i = 0; i < variable_count(inst); ++i) decref(inst->keys[i]);
        free(inst->keys);
        inst->keys = NULL;
    }
    decref(inst->step), decref(inst->setup), decref(inst->namespace), decref(inst->runtime);
    inst->runtime = inst->step = inst->setup = inst->namespace = NULL;
}

static void free_instance_memory(Instance *inst) {
    if (inst->string_cache) {
        for (size_t i = 0; i < inst->n_strings; ++i) free(inst->string_cache[i]);
        free(inst->string_cache);
    }
    free(inst->settable);
    free(inst->step_pull), free(inst->step_written);
    free(inst->reals), free(inst->integers), free(inst->booleans), free(inst->changed), free(inst->is_changed);
    if (inst->names) free(inst->names[0]);
    free(inst->names);
    free(inst->name);
    inst->magic = 0;
    free(inst);
}

/* Variable names ("\0"-separated bytes from the runtime) for error messages. */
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

/* Write the values the host set since the last call into the slave's __dict__. With the GIL. */
static fmi2Status push_values(Instance *inst) {
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < inst->n_changed; ++i) {
        fmi2ValueReference vr = inst->changed[i];
        inst->is_changed[vr] = 0;
        if (status != fmi2OK) continue;
        PyObject *value;
        if (vr < inst->n_reals) value = py.PyFloat_FromDouble(inst->reals[vr]);
        else if (vr < inst->n_reals + inst->n_integers) value = py.PyLong_FromLong(inst->integers[vr - inst->n_reals]);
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

static void mark_changed(Instance *inst, fmi2ValueReference vr) {
    if (!inst->is_changed[vr]) {
        inst->is_changed[vr] = 1;
        inst->changed[inst->n_changed++] = vr;
    }
}

static fmi2Status bad_value(Instance *inst, fmi2ValueReference vr, PyObject *value, const char *expected) {
    py.PyErr_Clear();
    PyObject *repr = value ? py.PyObject_Repr(value) : NULL;
    const char *text = repr ? py.PyUnicode_AsUTF8(repr) : NULL;
    if (!text) py.PyErr_Clear();
    LOG_ERROR(inst, "the slave's variable '%s' %s%s, not %s", inst->names[vr], value ? "holds " : "was deleted",
              value ? (text ? text : "(unprintable)") : "", expected);
    decref(repr);
    return fmi2Error;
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

/* Read every Real, Integer and Boolean variable back. With the GIL.
 * checking (the FMI function's name, or NULL): the call ends a stretch of steps, so a parameter or
 * input whose value differs from the host's was assigned by step(), which FMI forbids and the
 * host did not see (pull_step_values skips them); say so with a warning. */
static fmi2Status pull_values(Instance *inst, const char *checking) {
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

/* Read back what a step may have changed: parameters and inputs are the host's while stepping,
 * and skipping them is most of a step's copying for a slave with many parameters. With the GIL. */
static fmi2Status pull_step_values(Instance *inst) {
    int differs;
    for (size_t i = 0; i < inst->n_step_pull; ++i) {
        fmi2Status status = pull_value(inst, inst->step_pull[i], &differs);
        if (status != fmi2OK) return status;
    }
    return fmi2OK;
}

/* Build the Python instance: bootstrap (runpy.run_path) then runtime buffers. Called with the GIL. */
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
        /* value references are numbered Reals first, then Integers, Booleans, Strings */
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
        inst->step_pull = calloc(n, sizeof(fmi2ValueReference));
        inst->step_written = calloc(n, 1);
        inst->reals = calloc(inst->n_reals + 1, sizeof(double));
        inst->integers = calloc(inst->n_integers + 1, sizeof(int));
        inst->booleans = calloc(inst->n_booleans + 1, sizeof(int));
        inst->string_cache = calloc(inst->n_strings + 1, sizeof(char *));
        failed = !inst->keys || !inst->settable || !inst->is_changed || !inst->changed || !inst->step_pull || !inst->step_written || !inst->reals ||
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
    if (!failed) failed = load_names(inst);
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

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)visible;
    if (!functions) {
        fprintf(stderr, "[pyfmu %s] fmi2Instantiate: the callback functions structure is NULL\n",
                instanceName ? instanceName : "?");
        return NULL;
    }
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->magic = PYFMU_MAGIC;
    inst->callbacks = *functions;
    inst->logging_on = loggingOn != fmi2False;
    inst->categories = (1u << CATEGORY_COUNT) - 1;
    inst->state = S_INSTANTIATED;
    inst->name = strdup(instanceName ? instanceName : "");
    if (!inst->name) {
        free(inst);
        return NULL;
    }
    if (!instanceName || !instanceName[0]) {
        LOG_ERROR(inst, "fmi2Instantiate: the instance name is empty or NULL");
        goto fail;
    }
    if (fmuType != fmi2CoSimulation) {
        LOG_ERROR(inst, "fmi2Instantiate: this FMU supports co-simulation only (fmuType %d requested)", (int)fmuType);
        goto fail;
    }
    char resources[PYFMU_TEXT];
    if (fmuResourceLocation && fmuResourceLocation[0]) {
        if (decode_uri(fmuResourceLocation, resources, sizeof resources)) {
            LOG_ERROR(inst, "fmi2Instantiate: cannot use the resource location '%s' (expected a file: URI)",
                      fmuResourceLocation);
            goto fail;
        }
    } else if (resources_beside_binary(resources, sizeof resources)) {
        LOG_ERROR(inst, "fmi2Instantiate: no fmuResourceLocation given and no resources directory found beside the binary");
        goto fail;
    }
    Record rec;
    char error[2 * PYFMU_TEXT];
    if (read_record(resources, &rec, error, sizeof error)) {
        LOG_ERROR(inst, "fmi2Instantiate: %s", error);
        goto fail;
    }
    if (!fmuGUID || strcmp(fmuGUID, rec.guid) != 0) {
        LOG_ERROR(inst, "fmi2Instantiate: wrong GUID '%s'; this FMU is %s", fmuGUID ? fmuGUID : "(null)", rec.guid);
        goto fail;
    }
    if (ensure_python(&rec, error, sizeof error)) {
        LOG_ERROR(inst, "fmi2Instantiate: %s", error);
        goto fail;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    int failed = create_python_side(inst, resources);
    if (failed) release_python_side(inst);
    py.PyGILState_Release(gil);
    if (failed) goto fail;
    return inst;
fail:
    free_instance_memory(inst);
    return NULL;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    if (!c) return; /* like free(NULL) */
    Instance *inst = checked(c, "fmi2FreeInstance", S_ANY_BUT_FATAL | S_FATAL);
    if (!inst) return;
    if (inst->runtime && python_usable()) {
        PyGILState_STATE gil = py.PyGILState_Ensure();
        if (inst->state != S_FATAL) call_runtime(inst, "terminate", py.PyTuple_New(0), "fmi2FreeInstance");
        release_python_side(inst);
        py.PyGILState_Release(gil);
    }
    free_instance_memory(inst);
}

/* ------------------------------------------------------------------ initialisation and termination */

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *inst = checked(c, "fmi2SetupExperiment", S_INSTANTIATED);
    if (!inst) return fmi2Error;
    (void)toleranceDefined, (void)tolerance;
    if (stopTimeDefined && stopTime < startTime) {
        LOG_ERROR(inst, "fmi2SetupExperiment: stopTime %.17g is before startTime %.17g", stopTime, startTime);
        return fmi2Error;
    }
    inst->start_time = inst->time = inst->last_successful_time = startTime;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = checked(c, "fmi2EnterInitializationMode", S_INSTANTIATED);
    if (!inst) return fmi2Error;
    inst->state = S_INITIALIZATION;
    inst->dirty = 1;
    return fmi2OK;
}

/* Run setup() if anything changed since it last ran (initialisation mode only). */
static fmi2Status refresh_initial_values(Instance *inst) {
    if (inst->state != S_INITIALIZATION || !inst->dirty) return fmi2OK;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = call_runtime(inst, "setup", py.Py_BuildValue("(d)", inst->start_time), NULL);
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) inst->dirty = 0;
    return settle(inst, status);
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = checked(c, "fmi2ExitInitializationMode", S_INITIALIZATION);
    if (!inst) return fmi2Error;
    fmi2Status status = refresh_initial_values(inst);
    if (status <= fmi2Warning) {
        inst->state = S_STEP_COMPLETE;
        inst->time = inst->last_successful_time = inst->start_time;
    }
    return status;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = checked(c, "fmi2Terminate", S_STEP_COMPLETE | S_STEP_FAILED | S_ERROR);
    if (!inst) return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = call_runtime(inst, "terminate", py.PyTuple_New(0), "fmi2Terminate");
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) inst->state = S_TERMINATED;
    return settle(inst, status);
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = checked(c, "fmi2Reset", S_ANY_BUT_FATAL);
    if (!inst) return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    inst->n_changed = 0; /* the host's changes die with the old slave object */
    memset(inst->is_changed, 0, variable_count(inst));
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
    if (status <= fmi2Warning) {
        inst->state = S_INSTANTIATED;
        inst->start_time = inst->time = inst->last_successful_time = 0.0;
        inst->terminate_requested = 0;
        inst->dirty = 0;
    }
    return settle(inst, status);
}

/* ------------------------------------------------------------------ values */

enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING };
static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean", "String"};

static void type_range(const Instance *inst, int type, size_t *offset, size_t *count) {
    size_t counts[] = {inst->n_reals, inst->n_integers, inst->n_booleans, inst->n_strings};
    *offset = 0;
    for (int t = 0; t < type; ++t) *offset += counts[t];
    *count = counts[type];
}

static const char *variable_name(const Instance *inst, fmi2ValueReference vr) {
    return inst->names && vr < inst->n_names ? inst->names[vr] : "?";
}

/* Validates a Get/Set call; on success *offset is the first value reference of the type. */
static int check_access(Instance *inst, const char *function, int type, int setting, const fmi2ValueReference vr[],
                        size_t nvr, const void *values, size_t *offset) {
    int allowed = setting ? (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE) : S_READABLE;
    if (!checked(inst, function, allowed)) return -1;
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
                      "(FMI 2.0: before initialisation only start-valued variables, during it exact ones and inputs, "
                      "while stepping inputs and tunable parameters)", function, variable_name(inst, vr[i]), vr[i],
                      state_name(inst->state));
            return -1;
        }
    }
    return 0;
}

static fmi2Status before_get(Instance *inst) {
    return inst->state == S_INITIALIZATION ? refresh_initial_values(inst) : fmi2OK;
}

static void after_set(Instance *inst, size_t nvr) {
    if (nvr && inst->state == S_INITIALIZATION) inst->dirty = 1;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *inst = c;
    size_t offset;
    if (check_access(inst, "fmi2GetReal", T_REAL, 0, vr, nvr, value, &offset)) return fmi2Error;
    fmi2Status status = before_get(inst);
    if (status > fmi2Warning) return status;
    for (size_t i = 0; i < nvr; ++i) value[i] = inst->reals[vr[i] - offset];
    return status;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *inst = c;
    size_t offset;
    if (check_access(inst, "fmi2GetInteger", T_INTEGER, 0, vr, nvr, value, &offset)) return fmi2Error;
    fmi2Status status = before_get(inst);
    if (status > fmi2Warning) return status;
    for (size_t i = 0; i < nvr; ++i) value[i] = inst->integers[vr[i] - offset];
    return status;
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *inst = c;
    size_t offset;
    if (check_access(inst, "fmi2GetBoolean", T_BOOLEAN, 0, vr, nvr, value, &offset)) return fmi2Error;
    fmi2Status status = before_get(inst);
    if (status > fmi2Warning) return status;
    for (size_t i = 0; i < nvr; ++i) value[i] = inst->booleans[vr[i] - offset] ? fmi2True : fmi2False;
    return status;
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    Instance *inst = c;
    size_t offset;
    if (check_access(inst, "fmi2GetString", T_STRING, 0, vr, nvr, value, &offset)) return fmi2Error;
    fmi2Status status = before_get(inst);
    if (status > fmi2Warning || nvr == 0) return status;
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

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *inst = c;
    size_t offset;
    if (check_access(inst, "fmi2SetReal", T_REAL, 1, vr, nvr, value, &offset)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        inst->reals[vr[i] - offset] = value[i];
        mark_changed(inst, vr[i]);
    }
    after_set(inst, nvr);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *inst = c;
    size_t offset;
    if (check_access(inst, "fmi2SetInteger", T_INTEGER, 1, vr, nvr, value, &offset)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        inst->integers[vr[i] - offset] = value[i];
        mark_changed(inst, vr[i]);
    }
    after_set(inst, nvr);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    Instance *inst = c;
    size_t offset;
    if (check_access(inst, "fmi2SetBoolean", T_BOOLEAN, 1, vr, nvr, value, &offset)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        inst->booleans[vr[i] - offset] = value[i] != fmi2False;
        mark_changed(inst, vr[i]);
    }
    after_set(inst, nvr);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    Instance *inst = c;
    size_t offset;
    if (check_access(inst, "fmi2SetString", T_STRING, 1, vr, nvr, value, &offset)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i)
        if (!value[i]) {
            LOG_ERROR(inst, "fmi2SetString: value for '%s' is NULL", variable_name(inst, vr[i]));
            return fmi2Error;
        }
    if (nvr == 0) return fmi2OK;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr && status == fmi2OK; ++i) {
        PyObject *text = py.PyUnicode_FromString(value[i]);
        if (!text) {
            py.PyErr_Clear();
            LOG_ERROR(inst, "fmi2SetString: the value for '%s' is not valid UTF-8", variable_name(inst, vr[i]));
            status = fmi2Error;
        } else if (py.PyDict_SetItem(inst->namespace, inst->keys[vr[i]], text)) {
            log_python_exception(inst, fmi2Error, "fmi2SetString");
            status = fmi2Error;
        }
        decref(text);
    }
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) after_set(inst, nvr);
    return status;
}

/* ------------------------------------------------------------------ stepping */

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *inst = checked(c, "fmi2DoStep", S_STEP_COMPLETE);
    if (!inst) return fmi2Error;
    if (!(communicationStepSize > 0.0)) {
        LOG_ERROR(inst, "fmi2DoStep: communicationStepSize must be positive, got %.17g", communicationStepSize);
        return fmi2Error;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = push_values(inst);
    if (status <= fmi2Warning) {
        PyObject *arguments = py.Py_BuildValue("(dd)", currentCommunicationPoint, communicationStepSize);
        PyObject *result = arguments ? py.PyObject_CallObject(inst->step, arguments) : NULL;
        decref(arguments);
        status = consume_messages(inst, result, "step");
        fmi2Status pulled = pull_step_values(inst);
        if (pulled > status) status = pulled;
    }
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) {
        inst->time = inst->last_successful_time = currentCommunicationPoint + communicationStepSize;
    } else if (status == fmi2Discard) {
        inst->state = S_STEP_FAILED;
        inst->terminate_requested = 1;
        inst->last_successful_time = currentCommunicationPoint;
    }
    return settle(inst, status);
}

static fmi2Status unsupported(fmi2Component c, const char *function, const char *reason) {
    Instance *inst = checked(c, function, S_ANY_BUT_FATAL | S_FATAL);
    if (inst) LOG_ERROR(inst, "%s is not supported: %s", function, reason);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep", "fmi2DoStep runs synchronously and never returns fmi2Pending");
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", "the FMU does not interpolate inputs (canInterpolateInputs=false)");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "the FMU provides no output derivatives (maxOutputDerivativeOrder=0)");
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                                    const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative=false");
}

/* ------------------------------------------------------------------ status inquiry */

#define S_STATUS_QUERY (S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    Instance *inst = checked(c, "fmi2GetStatus", S_STATUS_QUERY);
    if (!inst) return fmi2Error;
    (void)value;
    LOG_ERROR(inst, "fmi2GetStatus(%d): fmi2DoStep never returns fmi2Pending, so there is no asynchronous status", (int)s);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = checked(c, "fmi2GetRealStatus", S_STATUS_QUERY);
    if (!inst) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || !value) {
        LOG_ERROR(inst, "fmi2GetRealStatus: only fmi2LastSuccessfulTime (%d) with a non-NULL value is defined, got kind %d",
                  (int)fmi2LastSuccessfulTime, (int)s);
        return fmi2Error;
    }
    *value = inst->last_successful_time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    Instance *inst = checked(c, "fmi2GetIntegerStatus", S_STATUS_QUERY);
    if (!inst) return fmi2Error;
    (void)value;
    LOG_ERROR(inst, "fmi2GetIntegerStatus(%d): FMI 2.0 defines no integer status", (int)s);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *inst = checked(c, "fmi2GetBooleanStatus", S_STATUS_QUERY);
    if (!inst) return fmi2Error;
    if (s != fmi2Terminated || !value) {
        LOG_ERROR(inst, "fmi2GetBooleanStatus: only fmi2Terminated (%d) with a non-NULL value is defined, got kind %d",
                  (int)fmi2Terminated, (int)s);
        return fmi2Error;
    }
    *value = inst->terminate_requested ? fmi2True : fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    Instance *inst = checked(c, "fmi2GetStringStatus", S_STATUS_QUERY);
    if (!inst) return fmi2Error;
    (void)value;
    LOG_ERROR(inst, "fmi2GetStringStatus(%d): fmi2DoStep never returns fmi2Pending, so nothing is pending", (int)s);
    return fmi2Error;
}

/* ------------------------------------------------------------------ FMU state */

static const char SERIAL_MAGIC[8] = {'P', 'Y', 'F', 'M', 'U', 'S', 'T', '1'};

typedef struct {
    char magic[8];
    double time, last_successful_time;
    int32_t state, terminate_requested, dirty, reserved;
    uint64_t payload_size;
} SerialHeader;

static SavedState *checked_state(Instance *inst, const char *function, fmi2FMUstate state) {
    SavedState *saved = (SavedState *)state;
    if (!saved || saved->magic != PYFMU_STATE_MAGIC) {
        LOG_ERROR(inst, "%s: the FMU state pointer is NULL or not a state of this FMU", function);
        return NULL;
    }
    return saved;
}

static int state_capable(Instance *inst, const char *function) {
    if (inst->can_get_and_set_state) return 1;
    LOG_ERROR(inst, "%s is not supported: the slave sets can_get_and_set_state = False", function);
    return 0;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = checked(c, "fmi2GetFMUstate", S_ANY_BUT_FATAL);
    if (!inst || !state_capable(inst, "fmi2GetFMUstate")) return fmi2Error;
    if (!FMUstate) {
        LOG_ERROR(inst, "fmi2GetFMUstate: FMUstate is NULL");
        return fmi2Error;
    }
    SavedState *saved = NULL;
    if (*FMUstate && !(saved = checked_state(inst, "fmi2GetFMUstate", *FMUstate))) return fmi2Error;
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
    return settle(inst, status);
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *inst = checked(c, "fmi2SetFMUstate", S_ANY_BUT_FATAL);
    if (!inst || !state_capable(inst, "fmi2SetFMUstate")) return fmi2Error;
    SavedState *saved = checked_state(inst, "fmi2SetFMUstate", FMUstate);
    if (!saved) return fmi2Error;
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
    return settle(inst, status);
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = checked(c, "fmi2FreeFMUstate", S_ANY_BUT_FATAL | S_FATAL);
    if (!inst) return fmi2Error;
    if (!FMUstate || !*FMUstate) return fmi2OK;
    SavedState *saved = checked_state(inst, "fmi2FreeFMUstate", *FMUstate);
    if (!saved) return fmi2Error;
    if (python_usable()) {
        PyGILState_STATE gil = py.PyGILState_Ensure();
        decref(saved->python_state);
        decref(saved->serialized);
        py.PyGILState_Release(gil);
    }
    saved->magic = 0;
    free(saved);
    *FMUstate = NULL;
    return fmi2OK;
}

/* Common part of fmi2SerializedFMUstateSize and fmi2SerializeFMUstate: validates the arguments and
 * pickles the state once (the bytes stay with the SavedState, so *payload outlives the GIL). */
static fmi2Status serialized_payload(fmi2Component c, const char *function, fmi2FMUstate FMUstate, const void *out,
                                     Instance **inst, SavedState **saved, const char **payload, size_t *length) {
    *inst = checked(c, function, S_ANY_BUT_FATAL);
    if (!*inst || !state_capable(*inst, function)) return fmi2Error;
    *saved = checked_state(*inst, function, FMUstate);
    if (!*saved) return fmi2Error;
    if (!out) {
        LOG_ERROR(*inst, "%s: the output argument is NULL", function);
        return fmi2Error;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = fmi2OK;
    if (!(*saved)->serialized)
        status = call_runtime_value(*inst, "serialize", (*saved)->python_state, &(*saved)->serialized);
    char *data = NULL;
    Py_ssize_t size = 0;
    if (status <= fmi2Warning && py.PyBytes_AsStringAndSize((*saved)->serialized, &data, &size)) {
        py.PyErr_Clear();
        LOG_ERROR(*inst, "%s: the runtime did not return bytes", function);
        status = fmi2Error;
    }
    py.PyGILState_Release(gil);
    *payload = data;
    *length = (size_t)size;
    return settle(*inst, status);
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    Instance *inst;
    SavedState *saved;
    const char *payload;
    size_t length;
    fmi2Status status = serialized_payload(c, "fmi2SerializedFMUstateSize", FMUstate, size, &inst, &saved, &payload, &length);
    if (status <= fmi2Warning) *size = sizeof(SerialHeader) + length;
    return status;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    Instance *inst;
    SavedState *saved;
    const char *payload;
    size_t length;
    fmi2Status status = serialized_payload(c, "fmi2SerializeFMUstate", FMUstate, serializedState, &inst, &saved,
                                           &payload, &length);
    if (status > fmi2Warning) return status;
    if (size != sizeof(SerialHeader) + length) {
        LOG_ERROR(inst, "fmi2SerializeFMUstate: size is %zu but fmi2SerializedFMUstateSize gives %zu", size,
                  sizeof(SerialHeader) + length);
        return fmi2Error;
    }
    SerialHeader header;
    memset(&header, 0, sizeof header);
    memcpy(header.magic, SERIAL_MAGIC, sizeof SERIAL_MAGIC);
    header.time = saved->time;
    header.last_successful_time = saved->last_successful_time;
    header.state = saved->state;
    header.terminate_requested = saved->terminate_requested;
    header.dirty = saved->dirty;
    header.payload_size = (uint64_t)length;
    memcpy(serializedState, &header, sizeof header);
    memcpy(serializedState + sizeof header, payload, length);
    return status;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate) {
    Instance *inst = checked(c, "fmi2DeSerializeFMUstate", S_ANY_BUT_FATAL);
    if (!inst || !state_capable(inst, "fmi2DeSerializeFMUstate")) return fmi2Error;
    SerialHeader header;
    if (!serializedState || !FMUstate || size < sizeof header) {
        LOG_ERROR(inst, "fmi2DeSerializeFMUstate: NULL argument or %zu bytes, fewer than a state header", size);
        return fmi2Error;
    }
    memcpy(&header, serializedState, sizeof header);
    int known_state = header.state > 0 && header.state < S_FATAL && (header.state & (header.state - 1)) == 0;
    if (memcmp(header.magic, SERIAL_MAGIC, sizeof SERIAL_MAGIC) != 0 || header.payload_size != size - sizeof header ||
        !known_state) {
        LOG_ERROR(inst, "fmi2DeSerializeFMUstate: the %zu bytes are not a serialized state of a pyfmu_build FMU", size);
        return fmi2Error;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *bytes = py.PyBytes_FromStringAndSize(serializedState + sizeof header, (Py_ssize_t)header.payload_size);
    PyObject *python_state = NULL;
    fmi2Status status = bytes ? call_runtime_value(inst, "deserialize", bytes, &python_state)
                              : consume_messages(inst, NULL, "deserialize");
    decref(bytes);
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
