/*
 * c_host_me.c - a minimal FMI 2.0 Model Exchange host without Python, for the pyfmu_build tests and benchmark.
 *
 * usage: c_host_me UNZIPPED_FMU_DIR MODEL_IDENTIFIER GUID NX STEPS STEP_SIZE [REPEATS [INSTANCES]]
 * Integrates the FMU's NX continuous states with the classical RK4 method over STEPS steps of STEP_SIZE, inputs
 * at their start values, each stage being fmi2SetTime + fmi2SetContinuousStates + fmi2GetDerivatives (the order
 * of the arithmetic is that of tests/pyfmu_build/test_pyfmu_model_exchange.py's rk4, so the results compare bit
 * for bit).
 * INSTANCES (default 1) instances of the FMU are integrated side by side in lockstep.
 * Prints "state <instance> <i> <value %.17g>" after the last step and "seconds_per_evaluation <median over
 * REPEATS runs>" (each run: instantiate .. free). Exit status 0 on success, 1 on any non-OK status, 2 on
 * usage errors.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#define HOST_NAME "c_host_me"
#include "c_host_common.h"

#define MAX_STATES 64
#define MAX_INSTANCES 8

#define LOAD(name)                                                            \
    name##TYPE *name = (name##TYPE *)dlsym(library, #name);                   \
    if (!name) {                                                              \
        fprintf(stderr, "c_host_me: %s missing: %s\n", #name, dlerror());     \
        return 1;                                                             \
    }

int main(int argc, char **argv) {
    if (argc < 7 || argc > 9) {
        fprintf(stderr, "usage: %s DIR MODEL_IDENTIFIER GUID NX STEPS STEP_SIZE [REPEATS [INSTANCES]]\n", argv[0]);
        return 2;
    }
    long nx_argument = strtol(argv[4], NULL, 10), steps = strtol(argv[5], NULL, 10);
    double h = strtod(argv[6], NULL);
    int repeats = argc > 7 ? atoi(argv[7]) : 1;
    int count = argc > 8 ? atoi(argv[8]) : 1;
    if (nx_argument < 0 || nx_argument > MAX_STATES || repeats < 1 || repeats > 1000 || count < 1 ||
        count > MAX_INSTANCES || steps < 0 || !(h > 0.0)) {
        fprintf(stderr, "c_host_me: NX must be 0..%d, REPEATS 1..1000, INSTANCES 1..%d, STEPS >= 0, STEP_SIZE > 0\n",
                MAX_STATES, MAX_INSTANCES);
        return 2;
    }
    const size_t nx = (size_t)nx_argument;
    char path[4096], resources[4200];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(resources, sizeof resources, "file://%s/resources", argv[1]);
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        fprintf(stderr, "c_host_me: cannot load %s: %s\n", path, dlerror());
        return 1;
    }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2NewDiscreteStates) LOAD(fmi2EnterContinuousTimeMode)
    LOAD(fmi2GetContinuousStates) LOAD(fmi2SetContinuousStates) LOAD(fmi2SetTime) LOAD(fmi2GetDerivatives)
    LOAD(fmi2CompletedIntegratorStep) LOAD(fmi2GetNominalsOfContinuousStates) LOAD(fmi2Terminate)
    LOAD(fmi2FreeInstance)

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    double *seconds = calloc((size_t)repeats, sizeof(double));
    static double x[MAX_INSTANCES][MAX_STATES], k[4][MAX_STATES], stage[MAX_STATES];
    fmi2Component c[MAX_INSTANCES];
    for (int run = 0; run < repeats; ++run) {
        for (int i = 0; i < count; ++i) {
            char name[32];
            snprintf(name, sizeof name, "me%d", i);
            c[i] = fmi2Instantiate(name, fmi2ModelExchange, argv[3], resources, &callbacks, fmi2False, fmi2False);
            if (!c[i]) {
                fprintf(stderr, "c_host_me: fmi2Instantiate of %s failed\n", argv[2]);
                return 1;
            }
            CHECK(fmi2SetupExperiment(c[i], fmi2False, 0.0, 0.0, fmi2False, 0.0));
            CHECK(fmi2EnterInitializationMode(c[i]));
            CHECK(fmi2ExitInitializationMode(c[i]));
            fmi2EventInfo info = {fmi2True, fmi2False, fmi2False, fmi2False, fmi2False, 0.0};
            for (int iteration = 0; info.newDiscreteStatesNeeded && iteration < 100; ++iteration)
                CHECK(fmi2NewDiscreteStates(c[i], &info));
            if (info.newDiscreteStatesNeeded || info.terminateSimulation || info.nextEventTimeDefined) {
                fprintf(stderr, "c_host_me: the FMU reports events, which this host does not handle\n");
                return 1;
            }
            CHECK(fmi2EnterContinuousTimeMode(c[i]));
            CHECK(fmi2GetContinuousStates(c[i], x[i], nx));
            double nominal[MAX_STATES];
            CHECK(fmi2GetNominalsOfContinuousStates(c[i], nominal, nx));
        }
        double start = now();
        for (long step = 0; step < steps; ++step) {
            double t = step * h;
            for (int i = 0; i < count; ++i) {
                /* classical RK4: k1 at x, k2 at x + h/2 k1, k3 at x + h/2 k2, k4 at x + h k3 */
                static const double fraction[4] = {0.0, 0.5, 0.5, 1.0};
                for (int s = 0; s < 4; ++s) {
                    for (size_t j = 0; j < nx; ++j)
                        stage[j] = s == 0 ? x[i][j] : x[i][j] + fraction[s] * h * k[s - 1][j];
                    CHECK(fmi2SetTime(c[i], t + fraction[s] * h));
                    CHECK(fmi2SetContinuousStates(c[i], stage, nx));
                    CHECK(fmi2GetDerivatives(c[i], k[s], nx));
                }
                for (size_t j = 0; j < nx; ++j)
                    x[i][j] += h / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]);
                CHECK(fmi2SetTime(c[i], t + h));
                CHECK(fmi2SetContinuousStates(c[i], x[i], nx));
                fmi2Boolean enter_event_mode = fmi2False, terminate = fmi2False;
                CHECK(fmi2CompletedIntegratorStep(c[i], fmi2True, &enter_event_mode, &terminate));
                if (enter_event_mode || terminate) {
                    fprintf(stderr, "c_host_me: the FMU asked for Event Mode or termination\n");
                    return 1;
                }
            }
        }
        seconds[run] = (now() - start) / (double)(steps > 0 ? 4 * steps * count : 1);
        for (int i = 0; i < count; ++i) {
            CHECK(fmi2Terminate(c[i]));
            fmi2FreeInstance(c[i]);
        }
    }
    for (int i = 0; i < count; ++i)
        for (size_t j = 0; j < nx; ++j) printf("state %d %zu %.17g\n", i, j, x[i][j]);
    printf("seconds_per_evaluation %.9g\n", median(seconds, (size_t)repeats));
    free(seconds);
    dlclose(library);
    return 0;
}
