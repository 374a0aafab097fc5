/*
 * fmi3_c_host.c - a minimal FMI 3.0 co-simulation host without Python, for the pyfmu_build FMI 3.0 tests.
 *
 * usage: fmi3_c_host UNZIPPED_FMU_DIR MODEL_IDENTIFIER TOKEN STEPS STEP_SIZE INPUT_VRS OUTPUT_VRS [CLOCK_VR]
 *   INPUT_VRS / OUTPUT_VRS: comma-separated Float64 value references ("-" for none).
 * Each step sets input k to ((step + k) % 5) * 0.5 (exact in binary, as tests/pyfmu_build/c_host.c does) and
 * calls fmi3DoStep. With CLOCK_VR the host uses event mode and ticks that input clock at every step: in Event
 * Mode it sets the inputs, fmi3SetClock, fmi3UpdateDiscreteStates, then fmi3EnterStepMode and fmi3DoStep.
 * After half of the steps it takes and serializes an FMU state; after the last it deserializes and restores it,
 * replays the second half and checks that every output is bit for bit the same ("replay identical").
 * Prints "output <vr> <value %.17g>" after the last step. Exit status 0 on success, 1 on any non-OK status or a
 * replay that differs, 2 on usage errors.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"

static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d|%s] %s\n", (int)status, category ? category : "?", message ? message : "?");
}

static size_t parse_vrs(const char *text, fmi3ValueReference *out, size_t capacity) {
    size_t n = 0;
    if (strcmp(text, "-") == 0) return 0;
    char *copy = strdup(text), *save = NULL;
    for (char *token = strtok_r(copy, ",", &save); token && n < capacity; token = strtok_r(NULL, ",", &save))
        out[n++] = (fmi3ValueReference)strtoul(token, NULL, 10);
    free(copy);
    return n;
}

#define CHECK(call)                                                                   \
    do {                                                                              \
        fmi3Status status_ = (call);                                                  \
        if (status_ != fmi3OK) {                                                      \
            fprintf(stderr, "fmi3_c_host: %s returned status %d\n", #call, (int)status_); \
            return 1;                                                                 \
        }                                                                             \
    } while (0)

#define LOAD(name)                                                                      \
    name##TYPE *name = (name##TYPE *)dlsym(library, #name);                             \
    if (!name) {                                                                        \
        fprintf(stderr, "fmi3_c_host: %s missing\n", #name);                            \
        return 1;                                                                       \
    }

int main(int argc, char **argv) {
    if (argc != 8 && argc != 9) {
        fprintf(stderr, "usage: %s DIR MODEL_IDENTIFIER TOKEN STEPS STEP_SIZE INPUT_VRS OUTPUT_VRS [CLOCK_VR]\n",
                argv[0]);
        return 2;
    }
    const char *dir = argv[1], *identifier = argv[2], *token = argv[3];
    long steps = strtol(argv[4], NULL, 10);
    double h = strtod(argv[5], NULL);
    fmi3ValueReference inputs[64], outputs[64], clock = 0;
    size_t n_in = parse_vrs(argv[6], inputs, 64), n_out = parse_vrs(argv[7], outputs, 64);
    int clocked = argc == 9;
    if (clocked) clock = (fmi3ValueReference)strtoul(argv[8], NULL, 10);
    if (steps < 2 || !(h > 0)) {
        fprintf(stderr, "fmi3_c_host: STEPS must be at least 2 and STEP_SIZE positive\n");
        return 2;
    }
    char path[4200], resources[4200];
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", dir, identifier);
    snprintf(resources, sizeof resources, "%s/resources/", dir);
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        fprintf(stderr, "fmi3_c_host: %s\n", dlerror());
        return 1;
    }
    LOAD(fmi3InstantiateCoSimulation)
    LOAD(fmi3EnterInitializationMode)
    LOAD(fmi3ExitInitializationMode)
    LOAD(fmi3EnterEventMode)
    LOAD(fmi3EnterStepMode)
    LOAD(fmi3SetClock)
    LOAD(fmi3UpdateDiscreteStates)
    LOAD(fmi3SetFloat64)
    LOAD(fmi3GetFloat64)
    LOAD(fmi3DoStep)
    LOAD(fmi3GetFMUState)
    LOAD(fmi3SetFMUState)
    LOAD(fmi3FreeFMUState)
    LOAD(fmi3SerializedFMUStateSize)
    LOAD(fmi3SerializeFMUState)
    LOAD(fmi3DeserializeFMUState)
    LOAD(fmi3Terminate)
    LOAD(fmi3FreeInstance)
    fmi3Instance instance = fmi3InstantiateCoSimulation("fmi3_c_host", token, resources, fmi3False, fmi3False,
                                                        clocked ? fmi3True : fmi3False, fmi3False, NULL, 0, NULL,
                                                        log_message, NULL);
    if (!instance) {
        fprintf(stderr, "fmi3_c_host: fmi3InstantiateCoSimulation failed\n");
        return 1;
    }
    CHECK(fmi3EnterInitializationMode(instance, fmi3False, 0.0, 0.0, fmi3False, 0.0));
    CHECK(fmi3ExitInitializationMode(instance));
    double first[64] = {0}, values[64];
    fmi3FMUState state = NULL;
    fmi3Byte *bytes = NULL;
    size_t size = 0;
    for (int pass = 0; pass < 2; ++pass) {
        for (long step = pass ? steps / 2 : 0; step < steps; ++step) {
            if (!pass && step == steps / 2) {
                CHECK(fmi3GetFMUState(instance, &state));
                CHECK(fmi3SerializedFMUStateSize(instance, state, &size));
                bytes = malloc(size);
                CHECK(fmi3SerializeFMUState(instance, state, bytes, size));
                CHECK(fmi3FreeFMUState(instance, &state));
            }
            double in[64];
            for (size_t k = 0; k < n_in; ++k) in[k] = (double)((step + (long)k) % 5) * 0.5;
            if (clocked && step > 0) CHECK(fmi3EnterEventMode(instance));
            CHECK(fmi3SetFloat64(instance, inputs, n_in, in, n_in));
            if (clocked) {
                fmi3Clock active = fmi3True;
                fmi3Boolean update, terminate, nominals, values_changed, defined;
                fmi3Float64 next;
                CHECK(fmi3SetClock(instance, &clock, 1, &active));
                CHECK(fmi3UpdateDiscreteStates(instance, &update, &terminate, &nominals, &values_changed, &defined,
                                               &next));
                CHECK(fmi3EnterStepMode(instance));
            }
            fmi3Boolean event, terminate, early;
            fmi3Float64 last;
            CHECK(fmi3DoStep(instance, (double)step * h, h, fmi3True, &event, &terminate, &early, &last));
        }
        CHECK(fmi3GetFloat64(instance, outputs, n_out, pass ? values : first, n_out));
        if (!pass) {
            CHECK(fmi3DeserializeFMUState(instance, bytes, size, &state));
            CHECK(fmi3SetFMUState(instance, state));
            CHECK(fmi3FreeFMUState(instance, &state));
        }
    }
    free(bytes);
    if (memcmp(first, values, n_out * sizeof(double)) != 0) {
        fprintf(stderr, "fmi3_c_host: the replay from the deserialized state differs\n");
        return 1;
    }
    printf("replay identical\n");
    for (size_t k = 0; k < n_out; ++k) printf("output %u %.17g\n", outputs[k], first[k]);
    CHECK(fmi3Terminate(instance));
    fmi3FreeInstance(instance);
    return 0;
}
