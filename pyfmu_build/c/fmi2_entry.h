/*
 * fmi2_entry.h - the checked entry of every FMI 2.0 function taking an instance, shared by the co-simulation
 * (fmi2_functions.c) and Model Exchange (fmi2_model_exchange.c) entry points: one state machine, read in
 * one place per file through each function's MASK_<function>.
 */
#ifndef PYFMU_FMI2_ENTRY_H
#define PYFMU_FMI2_ENTRY_H

#include "instance.h"

#define ANY (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR | S_FATAL \
             | S_EVENT_MODE | S_CONTINUOUS_TIME)
#define ANY_BUT_FATAL (ANY & ~S_FATAL)

/* inst for c when c is an instance in one of allowed_states, else NULL after logging why (on stderr for a
 * pointer that is no instance, since it has no logger). */
Instance *fmi2_enter(fmi2Component c, const char *function, int allowed_states);

/* At the start of every entry point taking an instance (the parameter c): declares inst,
 * or returns fmi2Error for a pointer that is no instance or a call its state does not allow. */
#define ENTER(function)                                               \
    Instance *const inst = fmi2_enter(c, #function, MASK_##function); \
    if (!inst) return fmi2Error

#endif
