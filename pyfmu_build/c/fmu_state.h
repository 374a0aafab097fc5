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
/* function names the entry point in messages (fmi2GetFMUstate, fmi3SetFMUState, ...). */
fmi2Status save_state(Instance *inst, const char *function, SavedState *saved, fmi2FMUstate *FMUstate);
fmi2Status restore_state(Instance *inst, const char *function, const SavedState *saved);
void free_state(SavedState *saved);

/* The serialized bytes of saved (runtime.serialize), made once and kept with it so that *bytes
 * outlives the GIL; checks out (the host's output argument) for NULL. */
fmi2Status serialized_bytes(Instance *inst, const char *function, SavedState *saved, const void *out,
                            const char **bytes, size_t *length);
/* A new state from bytes serialized_bytes gave (possibly in another process), every byte checked by the
 * runtime before anything is kept; the instance is not touched. */
fmi2Status read_serialized(Instance *inst, const char *function, const fmi2Byte bytes[], size_t size,
                           fmi2FMUstate *FMUstate);


/* ---- the bodies of the FMI state functions after the entry's state check, shared by FMI 2.0 and 3.0;
 * function names the entry point in messages (fmi2GetFMUstate, fmi3GetFMUState, ...). A state the slave's
 * restore refuses, or bytes that are no state, leave the instance as it was (entry_refused). */

/* The end of a call that refused the host's request without harm to the instance: only a fatal outcome
 * changes its state. */
fmi2Status entry_refused(Instance *inst, fmi2Status status);
/* *FMUstate: a new state, or the one to overwrite when non-NULL. */
fmi2Status entry_get_state(Instance *inst, const char *function, void **FMUstate);
fmi2Status entry_set_state(Instance *inst, const char *function, void *FMUstate);
fmi2Status entry_free_state(Instance *inst, const char *function, void **FMUstate);
fmi2Status entry_state_size(Instance *inst, const char *function, void *FMUstate, size_t *size);
/* size_function names the size inquiry in the message for a size that is not its answer. */
fmi2Status entry_serialize(Instance *inst, const char *function, const char *size_function, void *FMUstate,
                           void *bytes, size_t size);
fmi2Status entry_deserialize(Instance *inst, const char *function, const void *bytes, size_t size, void **FMUstate);

#endif
