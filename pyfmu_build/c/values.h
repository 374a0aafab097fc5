/*
 * values.h - fmi2Get/Set of the four variable types, written once.
 */
#ifndef PYFMU_VALUES_H
#define PYFMU_VALUES_H

#include "instance.h"

/* In value-reference order (instance.h), which check_access relies on. */
typedef enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING } ValueType;

/* The body of fmi2Get<Type>/fmi2Set<Type> after the state check: values is the host's array of
 * fmi2Real, fmi2Integer, fmi2Boolean or fmi2String as type says; function names the entry point
 * in messages. */
fmi2Status get_values(Instance *inst, const char *function, ValueType type, const fmi2ValueReference vr[], size_t nvr,
                      void *values);
fmi2Status set_values(Instance *inst, const char *function, ValueType type, const fmi2ValueReference vr[], size_t nvr,
                      const void *values);

#endif
