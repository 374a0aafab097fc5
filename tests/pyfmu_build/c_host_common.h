/*
 * c_host_common.h - what the FMI 2.0 C hosts of the tests (c_host.c: co-simulation, c_host_me.c: Model Exchange)
 * share: a logger printing to stderr, a monotonic clock, the median of the timed runs, and CHECK, which ends main
 * with status 1 on any non-OK status. Define HOST_NAME (the program's name in messages) before including it.
 */
#ifndef C_HOST_COMMON_H
#define C_HOST_COMMON_H

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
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

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int compare(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The median of the n timings (sorted in place). */
static double median(double *values, size_t n) {
    qsort(values, n, sizeof(double), compare);
    return values[n / 2];
}

#define CHECK(call)                                                                      \
    do {                                                                                 \
        fmi2Status status_ = (call);                                                     \
        if (status_ != fmi2OK) {                                                         \
            fprintf(stderr, HOST_NAME ": %s returned status %d\n", #call, (int)status_); \
            return 1;                                                                    \
        }                                                                                \
    } while (0)

#endif
