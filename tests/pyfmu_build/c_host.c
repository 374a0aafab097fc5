/*
 * c_host.c - a minimal FMI 2.0 co-simulation host without Python, for the pyfmu_build tests and benchmark.
 *
 * usage: c_host UNZIPPED_FMU_DIR MODEL_IDENTIFIER GUID STEPS STEP_SIZE INPUT_VRS OUTPUT_VRS [REPEATS [more FMUs]]
 *   INPUT_VRS / OUTPUT_VRS: comma-separated Real value references ("-" for none); more FMUs: groups
 *   of UNZIPPED_FMU_DIR MODEL_IDENTIFIER GUID INPUT_VRS OUTPUT_VRS, run in the same process.
 * Each step sets input k to ((step + k) % 5) * 0.5 (exact in binary, so any host can reproduce it),
 * calls fmi2DoStep and reads the outputs. Prints "output <vr> <value %.17g>" after the last step and
 * "seconds_per_step <median over REPEATS runs>" (each run: instantiate .. free). Exit status 0 on
 * success, 1 on any non-OK status, 2 on usage errors.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HOST_NAME "c_host"
#include "c_host_common.h"

static size_t parse_vrs(const char *text, fmi2ValueReference *out, size_t capacity) {
    size_t n = 0;
    if (strcmp(text, "-") == 0) return 0;
    char *copy = strdup(text), *save = NULL;
    for (char *token = strtok_r(copy, ",", &save); token && n < capacity; token = strtok_r(NULL, ",", &save))
        out[n++] = (fmi2ValueReference)strtoul(token, NULL, 10);
    free(copy);
    return n;
}

/* One FMU of the process: its library, functions, instance and the variables it is driven by. */
typedef struct {
    const char *identifier, *guid;
    char resources[4200];
    void *library;
    fmi2InstantiateTYPE *fmi2Instantiate;
    fmi2SetupExperimentTYPE *fmi2SetupExperiment;
    fmi2EnterInitializationModeTYPE *fmi2EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *fmi2ExitInitializationMode;
    fmi2SetRealTYPE *fmi2SetReal;
    fmi2GetRealTYPE *fmi2GetReal;
    fmi2DoStepTYPE *fmi2DoStep;
    fmi2TerminateTYPE *fmi2Terminate;
    fmi2FreeInstanceTYPE *fmi2FreeInstance;
    fmi2Component c;
    fmi2ValueReference inputs[64], outputs[64];
    size_t n_in, n_out;
    double out[64];
} Fmu;

#define LOAD(fmu, name)                                                             \
    if (!((fmu)->name = (name##TYPE *)dlsym((fmu)->library, #name))) {              \
        fprintf(stderr, "c_host: %s missing: %s\n", #name, dlerror());              \
        return 1;                                                                   \
    }

static int open_fmu(Fmu *fmu, const char *dir, const char *identifier, const char *guid, const char *ins,
                    const char *outs) {
    char path[4096];
    fmu->identifier = identifier;
    fmu->guid = guid;
    fmu->n_in = parse_vrs(ins, fmu->inputs, 64);
    fmu->n_out = parse_vrs(outs, fmu->outputs, 64);
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, identifier);
    snprintf(fmu->resources, sizeof fmu->resources, "file://%s/resources", dir);
    fmu->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!fmu->library) {
        fprintf(stderr, "c_host: cannot load %s: %s\n", path, dlerror());
        return 1;
    }
    LOAD(fmu, fmi2Instantiate) LOAD(fmu, fmi2SetupExperiment) LOAD(fmu, fmi2EnterInitializationMode)
    LOAD(fmu, fmi2ExitInitializationMode) LOAD(fmu, fmi2SetReal) LOAD(fmu, fmi2GetReal) LOAD(fmu, fmi2DoStep)
    LOAD(fmu, fmi2Terminate) LOAD(fmu, fmi2FreeInstance)
    return 0;
}

/* usage: c_host DIR ID GUID STEPS STEP_SIZE INPUT_VRS OUTPUT_VRS [REPEATS [DIR ID GUID INPUT_VRS OUTPUT_VRS]...]
 * Further FMUs run in the same process, stepped in lockstep with the first (same inputs rule);
 * with more than one FMU the output lines are "output <ID> <vr> <value>". */
int main(int argc, char **argv) {
    if (argc < 8 || (argc > 9 && (argc - 9) % 5 != 0)) {
        fprintf(stderr, "usage: %s DIR MODEL_IDENTIFIER GUID STEPS STEP_SIZE INPUT_VRS OUTPUT_VRS "
                        "[REPEATS [DIR MODEL_IDENTIFIER GUID INPUT_VRS OUTPUT_VRS]...]\n", argv[0]);
        return 2;
    }
    long steps = strtol(argv[4], NULL, 10);
    double h = strtod(argv[5], NULL);
    int repeats = argc > 8 ? atoi(argv[8]) : 1;
    if (repeats < 1 || repeats > 1000) repeats = 1;
    size_t count = 1 + (argc > 9 ? (size_t)(argc - 9) / 5 : 0);
    Fmu *fmus = calloc(count, sizeof(Fmu));
    if (open_fmu(&fmus[0], argv[1], argv[2], argv[3], argv[6], argv[7])) return 1;
    for (size_t i = 1; i < count; ++i) {
        char **group = argv + 9 + 5 * (i - 1);
        if (open_fmu(&fmus[i], group[0], group[1], group[2], group[3], group[4])) return 1;
    }

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    double *seconds = calloc((size_t)repeats, sizeof(double));
    double in[64];
    for (int run = 0; run < repeats; ++run) {
        for (size_t i = 0; i < count; ++i) {
            Fmu *f = &fmus[i];
            f->c = f->fmi2Instantiate(f->identifier, fmi2CoSimulation, f->guid, f->resources, &callbacks, fmi2False,
                                      fmi2False);
            if (!f->c) {
                fprintf(stderr, "c_host: fmi2Instantiate of %s failed\n", f->identifier);
                return 1;
            }
            CHECK(f->fmi2SetupExperiment(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
            CHECK(f->fmi2EnterInitializationMode(f->c));
            CHECK(f->fmi2ExitInitializationMode(f->c));
        }
        double start = now();
        for (long step = 0; step < steps; ++step) {
            for (size_t i = 0; i < count; ++i) {
                Fmu *f = &fmus[i];
                for (size_t k = 0; k < f->n_in; ++k) in[k] = (double)((step + (long)k) % 5) * 0.5;
                CHECK(f->fmi2SetReal(f->c, f->inputs, f->n_in, in));
                CHECK(f->fmi2DoStep(f->c, step * h, h, fmi2True));
                CHECK(f->fmi2GetReal(f->c, f->outputs, f->n_out, f->out));
            }
        }
        seconds[run] = (now() - start) / (double)(steps > 0 ? steps : 1);
        for (size_t i = 0; i < count; ++i) {
            CHECK(fmus[i].fmi2Terminate(fmus[i].c));
            fmus[i].fmi2FreeInstance(fmus[i].c);
        }
    }
    for (size_t i = 0; i < count; ++i)
        for (size_t k = 0; k < fmus[i].n_out; ++k) {
            if (count > 1) printf("output %s %u %.17g\n", fmus[i].identifier, fmus[i].outputs[k], fmus[i].out[k]);
            else printf("output %u %.17g\n", fmus[i].outputs[k], fmus[i].out[k]);
        }
    printf("seconds_per_step %.9g\n", median(seconds, (size_t)repeats));
    free(seconds);
    for (size_t i = 0; i < count; ++i) dlclose(fmus[i].library);
    free(fmus);
    return 0;
}
