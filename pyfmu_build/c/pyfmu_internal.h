/*
 * pyfmu_internal.h - included first by every file of the pyfmu_build C wrapper, the FMI 2.0
 * co-simulation interface in front of a Python slave.
 *
 * The same sources are compiled into every FMU binary; everything FMU-specific lives in
 * resources/ (pyfmu_record.txt and the Python code). The files:
 *
 *   fmi2_functions.c  the 34 FMI 2.0 CS entry points (exported, with fmi2_model_exchange.c's 10) and
 *                     the table of the states each one allows; fmi2_entry.h their checked entry
 *   fmi2_model_exchange.c, fmi3_model_exchange.c
 *                     the Model Exchange entry points of a slave with continuous states
 *   continuous.c      what they share: the states and derivatives, evaluating the slave's derivatives()
 *   values.c          fmi2Get/Set for the four types, written once
 *   fmu_state.c       fmi2GetFMUstate and its relatives: taking, restoring, serializing states
 *   instance.c        the instance: value buffers, pushing them to and pulling them from the
 *                     slave, calls into the Python runtime, creating and releasing its Python side,
 *                     logging
 *   python_api.c      the Python C-API through pointers, starting the interpreter
 *   record.c          resources/pyfmu_record.txt and finding resources/
 *
 * Build (builder.py, and sources/BUILD.txt in every FMU):
 *   cc -std=c11 -O2 -fPIC -shared -fvisibility=hidden -Wall -Wextra -I<fmi2 headers>
 *      -I<Python include dir> fmi2_functions.c values.c ... -o <modelIdentifier>.so -ldl -lpthread
 * -fvisibility=hidden keeps what the files share among themselves out of the dynamic symbol
 * table: a host sees the FMI functions only, and nothing here can collide with its symbols.
 */
#ifndef PYFMU_INTERNAL_H
#define PYFMU_INTERNAL_H

/* before any system header, which read it: dladdr, RTLD_DEFAULT, strdup, realpath */
#define _GNU_SOURCE
/* Python.h ahead of the standard headers, as the C-API documentation requires; only its types and
 * declarations are used, the functions are called through python_api.h's pointers */
#include <Python.h>

#include "fmi2Functions.h"
/* FMI 3.0's types only (the entry points are fmi3_functions.c's): the instance keeps an FMI 3.0 logger */
#include "fmi3FunctionTypes.h"

/* room for a path or a record value */
#define PYFMU_TEXT 4096

#endif
