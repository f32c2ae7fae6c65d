/*
 * A plain FMI 3.0 co-simulation importer: dlopen the binary, fmi3InstantiateCoSimulation with a
 * log callback, enter and leave initialization, set an input, step, read outputs, free. It knows
 * nothing of Python: the FMU's binary finds one (docs/import-guide.md, "What your machine needs").
 *
 * usage: fmi3_importer [-f] UNZIPDIR MODEL_IDENTIFIER TOKEN STEP NSTEPS IN_VR IN_VALUE OUT_VR [OUT_VR...]
 *        (IN_VR -1: no input; -f: a failed instantiation is an expected outcome: say so, unload
 *        the FMU and return 0)
 * prints: one CSV line per step "time,out1,out2,...".
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

static void log_message(fmi3InstanceEnvironment env, fmi3Status s, fmi3String cat, fmi3String msg)
{
    fprintf(stderr, "[%s status %d] %s\n", cat ? cat : "", s, msg ? msg : "");
    (void)env;
}

#define LOAD(type, name) \
    type *name = (type *)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "missing symbol %s\n", #name); return 2; }

int main(int argc, char **argv)
{
    int may_fail = argc > 1 && strcmp(argv[1], "-f") == 0;
    if (may_fail) { argv++; argc--; }
    if (argc < 9) {
        fprintf(stderr, "usage: %s [-f] UNZIPDIR MODEL_IDENTIFIER TOKEN STEP NSTEPS IN_VR IN_VALUE OUT_VR...\n", argv[0]);
        return 2;
    }
    const char *dir = argv[1], *id = argv[2], *token = argv[3];
    double h = atof(argv[4]);
    int n = atoi(argv[5]);
    int has_input = atoi(argv[6]) >= 0;
    fmi3ValueReference in_vr = (fmi3ValueReference)(has_input ? atoi(argv[6]) : 0);
    double in_value = atof(argv[7]);
    int nout = argc - 8;
    fmi3ValueReference *out_vr = calloc(nout, sizeof *out_vr);
    double *y = calloc(nout, sizeof *y);
    for (int i = 0; i < nout; i++) out_vr[i] = (fmi3ValueReference)atoi(argv[8 + i]);

    char path[4096], resources[4096];
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", dir, id);
    snprintf(resources, sizeof resources, "%s/resources/", dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen failed: %s\n", dlerror()); return 2; }
    LOAD(fmi3InstantiateCoSimulationTYPE, fmi3InstantiateCoSimulation)
    LOAD(fmi3EnterInitializationModeTYPE, fmi3EnterInitializationMode)
    LOAD(fmi3ExitInitializationModeTYPE, fmi3ExitInitializationMode)
    LOAD(fmi3SetFloat64TYPE, fmi3SetFloat64)
    LOAD(fmi3GetFloat64TYPE, fmi3GetFloat64)
    LOAD(fmi3DoStepTYPE, fmi3DoStep)
    LOAD(fmi3TerminateTYPE, fmi3Terminate)
    LOAD(fmi3FreeInstanceTYPE, fmi3FreeInstance)

    fmi3Instance c = fmi3InstantiateCoSimulation("c_host", token, resources, fmi3False, fmi3True, fmi3False,
                                                 fmi3False, NULL, 0, NULL, log_message, NULL);
    if (!c && may_fail) {
        printf("fmi3InstantiateCoSimulation returned NULL\n");
        fflush(stdout);
        dlclose(lib);
        return 0;
    }
    if (!c) { fprintf(stderr, "fmi3InstantiateCoSimulation failed\n"); return 3; }
    if (fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) > fmi3Warning ||
        fmi3ExitInitializationMode(c) > fmi3Warning) { fprintf(stderr, "initialization failed\n"); return 3; }
    for (int k = 0; k < n; k++) {
        double t = k * h;
        fmi3Boolean event, terminate, early;
        fmi3Float64 last;
        if (has_input && fmi3SetFloat64(c, &in_vr, 1, &in_value, 1) > fmi3Warning) return 3;
        if (fmi3DoStep(c, t, h, fmi3True, &event, &terminate, &early, &last) > fmi3Warning) {
            fprintf(stderr, "fmi3DoStep failed at t=%g\n", t);
            return 4;
        }
        fmi3GetFloat64(c, out_vr, nout, y, nout);
        printf("%.17g", t + h);
        for (int i = 0; i < nout; i++) printf(",%.17g", y[i]);
        printf("\n");
    }
    fmi3Terminate(c);
    fmi3FreeInstance(c);
    free(out_vr);
    free(y);
    fflush(stdout);
    return 0;
}
