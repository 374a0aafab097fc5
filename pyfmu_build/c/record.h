/*
 * record.h - resources/pyfmu_record.txt, which builder.py writes: the GUID and the interpreter the
 * FMU was built with, so that a C host without Python can start that interpreter. A standalone
 * FMU's paths start with $RESOURCES (its runtime is inside resources/); read_record expands it.
 */
#ifndef PYFMU_RECORD_H
#define PYFMU_RECORD_H

#include "pyfmu_internal.h"

#define PYFMU_MAX_PATHS 32
#define PYFMU_MAX_PRELOADS 16
#define PYFMU_RESOURCES_TOKEN "$RESOURCES"

/* Fixed-size fields: read before any Python exists, and small enough for the stack. */
typedef struct {
    char guid[128];
    char python_version[32];
    char libpython[PYFMU_TEXT];
    char home[PYFMU_TEXT];
    char executable[PYFMU_TEXT];
    char paths[PYFMU_MAX_PATHS][PYFMU_TEXT];
    int path_count;
    /* shared libraries the runtime's extension modules link against, loaded before libpython */
    char preloads[PYFMU_MAX_PRELOADS][PYFMU_TEXT];
    int preload_count;
    /* the FMU carries its own runtime (standalone=1) */
    int standalone;
} Record;

/* Each returns 0, or -1 with the reason in error (read_record) or for the caller to give. */
int read_record(const char *resources, Record *rec, char *error, size_t error_size);
/* fmuResourceLocation (a file: URI) -> a directory path without trailing slash */
int decode_uri(const char *location, char *out, size_t out_size);
/* resources/ of the FMU this binary was unpacked from, for hosts passing no resource location */
int resources_beside_binary(char *out, size_t out_size);

#endif
