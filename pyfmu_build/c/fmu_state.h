/*
 * fmu_state.h - FMU states: the runtime's snapshot of the slave (runtime.get_state) plus the part
 * of the instance the C side keeps itself (FMI state, times, flags).
 */
#ifndef PYFMU_FMU_STATE_H
#define PYFMU_FMU_STATE_H

#include "instance.h"

typedef struct SavedState SavedState;

/* 1 if the slave allows FMU states; else logs that function is unsupported. */
int state_capable(Instance *inst, const char *function);
/* state as a SavedState, or NULL after logging that it is none (NULL or foreign). */
SavedState *checked_state(Instance *inst, const char *function, fmi2FMUstate state);

/* Snapshot the instance into saved (NULL: a new state) and store it in *FMUstate. */
fmi2Status save_state(Instance *inst, SavedState *saved, fmi2FMUstate *FMUstate);
fmi2Status restore_state(Instance *inst, const SavedState *saved);
void free_state(SavedState *saved);

/* The serialized bytes of saved (runtime.serialize), made once and kept with it so that *bytes
 * outlives the GIL; checks out (the host's output argument) for NULL. */
fmi2Status serialized_bytes(Instance *inst, const char *function, SavedState *saved, const void *out,
                            const char **bytes, size_t *length);
/* A new state from bytes serialized_bytes gave (possibly in another process), every byte checked by the
 * runtime before anything is kept; the instance is not touched. */
fmi2Status read_serialized(Instance *inst, const fmi2Byte bytes[], size_t size, fmi2FMUstate *FMUstate);

#endif
