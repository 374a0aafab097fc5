/*
 * record.c - reading resources/pyfmu_record.txt and finding resources/.
 */
#include "record.h"

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* value with a leading $RESOURCES replaced by the resources directory; -1 when it does not fit */
static int expand(const char *value, const char *resources, char *out, size_t out_size) {
    size_t token = strlen(PYFMU_RESOURCES_TOKEN);
    int written = strncmp(value, PYFMU_RESOURCES_TOKEN, token) == 0
                      ? snprintf(out, out_size, "%s%s", resources, value + token)
                      : snprintf(out, out_size, "%s", value);
    return written >= 0 && (size_t)written < out_size ? 0 : -1;
}

int read_record(const char *resources, Record *rec, char *error, size_t error_size) {
    char path[PYFMU_TEXT + 64];
    snprintf(path, sizeof path, "%s/pyfmu_record.txt", resources);
    FILE *file = fopen(path, "r");
    if (!file) {
        snprintf(error, error_size, "cannot open %s (is fmuResourceLocation the FMU's resources directory?)", path);
        return -1;
    }
    memset(rec, 0, sizeof *rec);
    char line[PYFMU_TEXT + 64];
    int number = 0, status = 0;
    while (fgets(line, sizeof line, file)) {
        ++number;
        size_t length = strlen(line);
        while (length && (line[length - 1] == '\n' || line[length - 1] == '\r')) line[--length] = '\0';
        if (!length || line[0] == '#') continue;
        char *eq = strchr(line, '=');
        if (!eq) {
            snprintf(error, error_size, "%s:%d: expected key=value", path, number);
            status = -1;
            break;
        }
        *eq = '\0';
        const char *key = line, *value = eq + 1;
        char *target = NULL;
        size_t target_size = PYFMU_TEXT;
        if (strcmp(key, "guid") == 0) target = rec->guid, target_size = sizeof rec->guid;
        else if (strcmp(key, "python_version") == 0) target = rec->python_version, target_size = sizeof rec->python_version;
        else if (strcmp(key, "libpython") == 0) target = rec->libpython;
        else if (strcmp(key, "home") == 0) target = rec->home;
        else if (strcmp(key, "executable") == 0) target = rec->executable;
        else if (strcmp(key, "path") == 0) {
            if (rec->path_count == PYFMU_MAX_PATHS) {
                snprintf(error, error_size, "%s:%d: more than %d module paths", path, number, PYFMU_MAX_PATHS);
                status = -1;
                break;
            }
            target = rec->paths[rec->path_count++];
        } else if (strcmp(key, "preload") == 0) {
            if (rec->preload_count == PYFMU_MAX_PRELOADS) {
                snprintf(error, error_size, "%s:%d: more than %d preloaded libraries", path, number, PYFMU_MAX_PRELOADS);
                status = -1;
                break;
            }
            target = rec->preloads[rec->preload_count++];
        } else if (strcmp(key, "standalone") == 0) {
            rec->standalone = strcmp(value, "1") == 0;
        }
        /* other keys (slave_module, ...) are the Python bootstrap's */
        if (target && expand(value, resources, target, target_size) != 0) {
            snprintf(error, error_size, "%s:%d: value of '%s' too long", path, number, key);
            status = -1;
            break;
        }
    }
    fclose(file);
    if (!status && (!rec->guid[0] || !rec->python_version[0])) {
        snprintf(error, error_size, "%s: missing guid or python_version", path);
        status = -1;
    }
    return status;
}

int decode_uri(const char *location, char *out, size_t out_size) {
    const char *path = location;
    if (strncmp(path, "file://localhost/", 17) == 0) path += 16;
    else if (strncmp(path, "file:///", 8) == 0) path += 7;
    else if (strncmp(path, "file:/", 6) == 0) path += 5;
    else if (strstr(path, "://")) return -1;
    size_t n = 0;
    for (const char *p = path; *p; ++p) {
        if (n + 1 >= out_size) return -1;
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            char *end = NULL;
            long value = strtol(hex, &end, 16);
            if (end == hex + 2) {
                out[n++] = (char)value;
                p += 2;
                continue;
            }
        }
        out[n++] = *p;
    }
    while (n > 1 && out[n - 1] == '/') --n;
    out[n] = '\0';
    return 0;
}

int resources_beside_binary(char *out, size_t out_size) {
    /* this function's own address names the .so it is in: binaries/linux64/x.so -> resources */
    Dl_info info;
    if (!dladdr((void *)&resources_beside_binary, &info) || !info.dli_fname) return -1;
    char *resolved = realpath(info.dli_fname, NULL);
    if (!resolved) return -1;
    for (int up = 0; up < 3; ++up) {
        char *slash = strrchr(resolved, '/');
        if (!slash) {
            free(resolved);
            return -1;
        }
        *slash = '\0';
    }
    int written = snprintf(out, out_size, "%s/resources", resolved);
    free(resolved);
    return written > 0 && (size_t)written < out_size ? 0 : -1;
}
