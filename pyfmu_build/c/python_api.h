/*
 * python_api.h - the Python C-API, called through pointers.
 *
 * The binary is not linked against libpython, so that a host can load it with RTLD_NOW whether
 * or not Python is present. In a Python host the pointers come from the process's global symbol
 * scope; in a C host from the libpython recorded at build time (record.h), which ensure_python
 * loads and starts.
 *
 * Every entry into Python is bracketed by py.PyGILState_Ensure/Release, so any host thread may
 * call an FMI function, holding the GIL or not.
 */
#ifndef PYFMU_PYTHON_API_H
#define PYFMU_PYTHON_API_H

#include "pyfmu_internal.h"
#include "record.h"

/* Every C-API function used anywhere in the wrapper; a missing one fails ensure_python. */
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
    X(PyDict_GetItem) X(PyDict_SetItem) X(PyObject_Repr) X(PyErr_SetInterrupt) X(PyErr_GivenExceptionMatches)

typedef struct {
#define PYFMU_DECLARE(name) __typeof__(&name) name;
    PYFMU_PY_FUNCTIONS(PYFMU_DECLARE)
#undef PYFMU_DECLARE
    PyObject *none;             /* &_Py_NoneStruct */
    PyObject **exc_keyboard_interrupt; /* &PyExc_KeyboardInterrupt */
    int (*is_finalizing)(void); /* _Py_IsFinalizing, optional */
    int ready;
} PythonApi;

/* Usable once ensure_python has succeeded. */
extern PythonApi py;

/* Make the Python API usable: the host's interpreter if one runs, else the recorded libpython,
 * started here. Thread-safe; 0, or -1 with the reason in error. */
int ensure_python(const Record *rec, char *error, size_t error_size);
/* False once the host's interpreter is shutting down or gone: then no Python object is touched. */
int python_usable(void);
/* Py_XDECREF through the pointers. */
void decref(PyObject *object);

#endif
