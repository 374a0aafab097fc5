/*
 * python_api.c - resolving the Python C-API and starting the interpreter.
 *
 * Python is never finalised: finalising from a library destructor while extension modules are
 * loaded is what crashes other wrappers at exit. The interpreter simply ends with the process.
 */
#include "python_api.h"

#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

PythonApi py;
/* instances may be created from several host threads at once; Python is started only once */
static pthread_mutex_t py_lock = PTHREAD_MUTEX_INITIALIZER;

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
    py.exc_keyboard_interrupt = (PyObject **)dlsym(handle, "PyExc_KeyboardInterrupt");
    if (!py.exc_keyboard_interrupt) {
        snprintf(error, error_size, "the Python library lacks the symbol PyExc_KeyboardInterrupt");
        return -1;
    }
    py.is_finalizing = (int (*)(void))dlsym(handle, "_Py_IsFinalizing");
    if (!py.is_finalizing) py.is_finalizing = (int (*)(void))dlsym(handle, "Py_IsFinalizing"); /* 3.13 */
    return 0;
}

/* The compiled-in Python headers and the bundled code fit this minor version only. A standalone
 * FMU in a host's interpreter of another version calls only functions whose signature every
 * Python 3 keeps (PyConfig is used only to start its own interpreter); whether its code runs there
 * is the bootstrap's to say, which names what that interpreter cannot import. */
static int check_version(const Record *rec, char *error, size_t error_size) {
    if (rec->standalone) return 0;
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

/* An isolated configuration from the record: the host's PYTHONHOME, PYTHONPATH or signal handling
 * must not change what the FMU runs. */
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
    /* a standalone runtime is precompiled; nothing is written into the host's unpacked FMU */
    if (rec->standalone) config.write_bytecode = 0;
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

int ensure_python(const Record *rec, char *error, size_t error_size) {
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
        /* the libraries the bundled extension modules link against, found by soname from here on */
        for (int i = 0; i < rec->preload_count; ++i) {
            if (!dlopen(rec->preloads[i], RTLD_NOW | RTLD_GLOBAL)) {
                snprintf(error, error_size, "cannot load %s, which this FMU's Python runtime needs: %s",
                         rec->preloads[i], dlerror());
                result = -1;
                goto done;
            }
        }
        /* RTLD_GLOBAL: extension modules such as numpy resolve their Py* symbols against it */
        void *handle = dlopen(rec->libpython, RTLD_NOW | RTLD_GLOBAL);
        if (!handle && rec->standalone) {
            snprintf(error, error_size, "cannot load this FMU's own Python runtime (%s): %s", rec->libpython, dlerror());
            result = -1;
            goto done;
        }
        if (!handle) {
            snprintf(error, error_size, "cannot load the Python this FMU was built with (%s): %s. Install "
                     "Python %s there or rebuild the FMU with pyfmu-build --standalone", rec->libpython, dlerror(),
                     rec->python_version);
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

int python_usable(void) {
    return py.ready && py.Py_IsInitialized() && !(py.is_finalizing && py.is_finalizing());
}

void decref(PyObject *object) {
    if (object) py.Py_DecRef(object);
}
