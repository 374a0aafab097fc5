/*
 * c_host.c - a minimal FMI 2.0 co-simulation host without Python, for the pyfmu_build tests and benchmark.
 *
 * usage: c_host UNZIPPED_FMU_DIR MODEL_IDENTIFIER GUID STEPS STEP_SIZE INPUT_VRS OUTPUT_VRS [REPEATS]
 *   INPUT_VRS / OUTPUT_VRS: comma-separated Real value references ("-" for none).
 * Each step sets input k to ((step + k) % 5) * 0.5 (exact in binary, so any host can reproduce it),
 * calls fmi2DoStep and reads the outputs. Prints "output <vr> <value %.17g>" after the last step and
 * "seconds_per_step <median over REPEATS runs>" (each run: instantiate .. free). Exit status 0 on
 * success, 1 on any non-OK status, 2 on usage errors.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s|%d|%s] ", name ? name : "?", (int)status, category ? category : "?");
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static size_t parse_vrs(const char *text, fmi2ValueReference *out, size_t capacity) {
    size_t n = 0;
    if (strcmp(text, "-") == 0) return 0;
    char *copy = strdup(text), *save = NULL;
    for (char *token = strtok_r(copy, ",", &save); token && n < capacity; token = strtok_r(NULL, ",", &save))
        out[n++] = (fmi2ValueReference)strtoul(token, NULL, 10);
    free(copy);
    return n;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int compare(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

#define CHECK(call)                                                                 \
    do {                                                                            \
        fmi2Status status_ = (call);                                                \
        if (status_ != fmi2OK) {                                                    \
            fprintf(stderr, "c_host: %s returned status %d\n", #call, (int)status_); \
            return 1;                                                               \
        }                                                                           \
    } while (0)

#define LOAD(name)                                                          \
    name##TYPE *name = (name##TYPE *)dlsym(library, #name);                \
    if (!name) {                                                            \
        fprintf(stderr, "c_host: %s missing: %s\n", #name, dlerror());      \
        return 1;                                                           \
    }

int main(int argc, char **argv) {
    if (argc < 8) {
        fprintf(stderr, "usage: %s DIR MODEL_IDENTIFIER GUID STEPS STEP_SIZE INPUT_VRS OUTPUT_VRS [REPEATS]\n", argv[0]);
        return 2;
    }
    const char *dir = argv[1], *identifier = argv[2], *guid = argv[3];
    long steps = strtol(argv[4], NULL, 10);
    double h = strtod(argv[5], NULL);
    fmi2ValueReference inputs[64], outputs[64];
    size_t n_in = parse_vrs(argv[6], inputs, 64), n_out = parse_vrs(argv[7], outputs, 64);
    int repeats = argc > 8 ? atoi(argv[8]) : 1;
    if (repeats < 1 || repeats > 1000) repeats = 1;

    char path[4096], resources[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, identifier);
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        fprintf(stderr, "c_host: cannot load %s: %s\n", path, dlerror());
        return 1;
    }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    double *seconds = calloc((size_t)repeats, sizeof(double));
    double in[64], out[64];
    for (int run = 0; run < repeats; ++run) {
        fmi2Component c = fmi2Instantiate("c_host", fmi2CoSimulation, guid, resources, &callbacks, fmi2False, fmi2False);
        if (!c) {
            fprintf(stderr, "c_host: fmi2Instantiate failed\n");
            return 1;
        }
        CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        CHECK(fmi2EnterInitializationMode(c));
        CHECK(fmi2ExitInitializationMode(c));
        double start = now();
        for (long step = 0; step < steps; ++step) {
            for (size_t k = 0; k < n_in; ++k) in[k] = (double)((step + (long)k) % 5) * 0.5;
            CHECK(fmi2SetReal(c, inputs, n_in, in));
            CHECK(fmi2DoStep(c, step * h, h, fmi2True));
            CHECK(fmi2GetReal(c, outputs, n_out, out));
        }
        seconds[run] = (now() - start) / (double)(steps > 0 ? steps : 1);
        CHECK(fmi2Terminate(c));
        fmi2FreeInstance(c);
    }
    for (size_t k = 0; k < n_out; ++k) printf("output %u %.17g\n", outputs[k], out[k]);
    qsort(seconds, (size_t)repeats, sizeof(double), compare);
    printf("seconds_per_step %.9g\n", seconds[repeats / 2]);
    free(seconds);
    dlclose(library);
    return 0;
}
