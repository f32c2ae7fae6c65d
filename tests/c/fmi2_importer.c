/*
 * A plain FMI 2.0 co-simulation importer, the way Simulink, Dymola and OpenModelica load an FMU:
 * dlopen the binary, instantiate with the standard callbacks, set inputs, step, read outputs,
 * save and restore the FMU state, free. It knows nothing of Python: the FMU's binary finds one
 * (docs/import-guide.md, "What your machine needs").
 *
 * usage: fmi2_importer [-f] UNZIPDIR MODEL_IDENTIFIER GUID STEP NSTEPS IN_VR IN_VALUE OUT_VR [OUT_VR...]
 *        (IN_VR -1: no input; -f: a failed fmi2Instantiate is an expected outcome: say so, unload
 *        the FMU and return 0, as a host that goes on after a failed instantiation)
 * prints: one CSV line per step "time,out1,out2,...", then "state-roundtrip ok" or "... FAILED".
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef int fmi2Status; /* 0 ok, 1 warning, 2 discard, 3 error, 4 fatal */

typedef struct {
    void (*logger)(fmi2ComponentEnvironment, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

static void logger(fmi2ComponentEnvironment env, const char *name, fmi2Status s, const char *cat, const char *msg, ...) {
    va_list ap;
    va_start(ap, msg);
    fprintf(stderr, "[%s status %d] ", name ? name : "?", s);
    vfprintf(stderr, msg, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

#define LOAD(name) \
    name##_t name = (name##_t)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "missing symbol %s\n", #name); return 2; }

typedef fmi2Component (*fmi2Instantiate_t)(const char *, int, const char *, const char *, const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*fmi2SetupExperiment_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*fmi2EnterInitializationMode_t)(fmi2Component);
typedef fmi2Status (*fmi2ExitInitializationMode_t)(fmi2Component);
typedef fmi2Status (*fmi2SetReal_t)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
typedef fmi2Status (*fmi2GetReal_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*fmi2DoStep_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*fmi2GetFMUstate_t)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*fmi2SetFMUstate_t)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*fmi2FreeFMUstate_t)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*fmi2Terminate_t)(fmi2Component);
typedef void (*fmi2FreeInstance_t)(fmi2Component);

int main(int argc, char **argv) {
    int may_fail = argc > 1 && strcmp(argv[1], "-f") == 0;
    if (may_fail) { argv++; argc--; }
    if (argc < 9) {
        fprintf(stderr, "usage: %s UNZIPDIR MODEL_IDENTIFIER GUID STEP NSTEPS IN_VR IN_VALUE OUT_VR...\n", argv[0]);
        return 2;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    double h = atof(argv[4]);
    int n = atoi(argv[5]);
    int has_input = atoi(argv[6]) >= 0;            /* -1: no input */
    fmi2ValueReference in_vr = (fmi2ValueReference)(has_input ? atoi(argv[6]) : 0);
    double in_value = atof(argv[7]);
    int nout = argc - 8;
    fmi2ValueReference *out_vr = calloc(nout, sizeof *out_vr);
    for (int i = 0; i < nout; i++) out_vr[i] = (fmi2ValueReference)atoi(argv[8 + i]);

    char path[4096], uri[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen failed: %s\n", dlerror()); return 2; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep)
    LOAD(fmi2GetFMUstate) LOAD(fmi2SetFMUstate) LOAD(fmi2FreeFMUstate) LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("c_host", 1 /* fmi2CoSimulation */, guid, uri, &cb, 0, 1);
    if (!c && may_fail) {
        printf("fmi2Instantiate returned NULL\n");
        fflush(stdout);
        dlclose(lib);
        return 0;
    }
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 3; }
    if (fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) > 1 || fmi2EnterInitializationMode(c) > 1 ||
        fmi2ExitInitializationMode(c) > 1) { fprintf(stderr, "initialization failed\n"); return 3; }
    double *y = calloc(nout, sizeof *y), *y_first = calloc((size_t)nout * n, sizeof *y);
    fmi2FMUstate state = NULL;
    int half = n / 2;
    for (int k = 0; k < n; k++) {
        double t = k * h;
        if (k == half && fmi2GetFMUstate(c, &state) > 1) { fprintf(stderr, "fmi2GetFMUstate failed\n"); return 3; }
        if (has_input && fmi2SetReal(c, &in_vr, 1, &in_value) > 1) { fprintf(stderr, "fmi2SetReal failed\n"); return 3; }
        fmi2Status s = fmi2DoStep(c, t, h, 1);
        if (s > 1) { fprintf(stderr, "fmi2DoStep returned %d at t=%g\n", s, t); return 4; }
        fmi2GetReal(c, out_vr, nout, y);
        printf("%.17g", t + h);
        for (int i = 0; i < nout; i++) { printf(",%.17g", y[i]); y_first[(size_t)k * nout + i] = y[i]; }
        printf("\n");
    }
    /* roll back to the middle and replay: the same outputs, bit for bit */
    int same = state != NULL && fmi2SetFMUstate(c, state) <= 1;
    for (int k = half; k < n && same; k++) {
        if (has_input) fmi2SetReal(c, &in_vr, 1, &in_value);
        if (fmi2DoStep(c, k * h, h, 1) > 1) same = 0;
        fmi2GetReal(c, out_vr, nout, y);
        for (int i = 0; i < nout; i++) if (memcmp(&y[i], &y_first[(size_t)k * nout + i], sizeof(double))) same = 0;
    }
    printf("state-roundtrip %s\n", same ? "ok" : "FAILED");
    if (state) fmi2FreeFMUstate(c, &state);
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    free(out_vr); free(y); free(y_first);
    fflush(stdout);
    return same ? 0 : 5;  /* a normal exit: the libraries' destructors run */
}
