/*
 * A plain C co-simulation host for FMI 2.0 FMUs: the Jacobi scheme of this project's master
 * (camless_fmu/cosim/master.py), the way a native tool runs several FMUs. It knows nothing of
 * Python: each FMU's binary finds its own.
 *
 * usage: fmi2_cosim PLAN OUT.csv
 *
 * PLAN (written by tests/test_host_matrix.py from the master's own wiring):
 *   NFMU NSTEPS STEP STOP
 *   per FMU: MODEL_IDENTIFIER GUID NIN NOUT, then its unpacked folder on a line of its own,
 *            then NIN triples (input value reference, source FMU, index among the source's
 *            outputs), then NOUT output value references
 *   NINIT and the FMUs in initialization order
 *   NREC and NREC pairs (FMU, index among its outputs)
 * OUT.csv: one row per communication point (the first after initialization) of the recorded
 * outputs. Exit status 0 on success, 3 when an FMU fails (its log on stderr).
 *
 * Initialization as the master's: every FMU enters initialization mode, then, in
 * initialization order and until nothing changes, each gets the outputs of its sources
 * (fmi2SetReal only if they changed) and its outputs are read; then each leaves it.
 * Each step: every input from the outputs of the last communication point, then every FMU steps.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    char id[256], guid[256], dir[4096];
    int nin, nout;
    fmi2ValueReference *in_vr, *out_vr;
    int *src, *src_out;
    double *in, *last_in, *out, *next_out;
    int has_last;
    void *lib;
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status s, fmi2String cat, fmi2String msg, ...)
{
    (void)env;
    va_list ap;
    va_start(ap, msg);
    fprintf(stderr, "[%s %s status %d] ", name ? name : "?", cat ? cat : "", s);
    vfprintf(stderr, msg, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

#define LOAD(f, field, name) \
    if (!(*(void **)&f->field = dlsym(f->lib, name))) { fprintf(stderr, "%s: no %s\n", f->id, name); return 2; }

static int open_fmu(Fmu *f)
{
    char path[4400];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", f->dir, f->id);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) { fprintf(stderr, "dlopen failed: %s\n", dlerror()); return 2; }
    LOAD(f, instantiate, "fmi2Instantiate") LOAD(f, setup, "fmi2SetupExperiment")
    LOAD(f, enter_init, "fmi2EnterInitializationMode") LOAD(f, exit_init, "fmi2ExitInitializationMode")
    LOAD(f, set_real, "fmi2SetReal") LOAD(f, get_real, "fmi2GetReal") LOAD(f, do_step, "fmi2DoStep")
    LOAD(f, terminate, "fmi2Terminate") LOAD(f, free_instance, "fmi2FreeInstance")
    return 0;
}

static double *alloc(int n) { return calloc(n > 0 ? n : 1, sizeof(double)); }

#define CHECK(call, what) \
    if ((call) > fmi2Warning) { fprintf(stderr, "%s: %s failed\n", f->id, what); return 3; }

/* the inputs of FMU f from the outputs of its sources (their `out` arrays) */
static void gather(Fmu *all, Fmu *f)
{
    for (int i = 0; i < f->nin; i++) f->in[i] = all[f->src[i]].out[f->src_out[i]];
}

int main(int argc, char **argv)
{
    if (argc != 3) { fprintf(stderr, "usage: %s PLAN OUT.csv\n", argv[0]); return 2; }
    FILE *plan = fopen(argv[1], "r");
    if (!plan) { perror(argv[1]); return 2; }
    int nfmu, nsteps, ninit, nrec;
    double h, stop;
    if (fscanf(plan, "%d %d %lf %lf", &nfmu, &nsteps, &h, &stop) != 4) return 2;
    Fmu *fmus = calloc(nfmu, sizeof *fmus);
    for (int k = 0; k < nfmu; k++) {
        Fmu *f = &fmus[k];
        if (fscanf(plan, "%255s %255s %d %d ", f->id, f->guid, &f->nin, &f->nout) != 4) return 2;
        if (!fgets(f->dir, sizeof f->dir, plan)) return 2;
        f->dir[strcspn(f->dir, "\n")] = '\0';
        f->in_vr = calloc(f->nin + 1, sizeof *f->in_vr);
        f->src = calloc(f->nin + 1, sizeof *f->src);
        f->src_out = calloc(f->nin + 1, sizeof *f->src_out);
        f->out_vr = calloc(f->nout + 1, sizeof *f->out_vr);
        for (int i = 0; i < f->nin; i++)
            if (fscanf(plan, "%u %d %d", &f->in_vr[i], &f->src[i], &f->src_out[i]) != 3) return 2;
        for (int i = 0; i < f->nout; i++)
            if (fscanf(plan, "%u", &f->out_vr[i]) != 1) return 2;
        f->in = alloc(f->nin), f->last_in = alloc(f->nin), f->out = alloc(f->nout), f->next_out = alloc(f->nout);
    }
    if (fscanf(plan, "%d", &ninit) != 1) return 2;
    int *init = calloc(ninit, sizeof *init);
    for (int i = 0; i < ninit; i++) if (fscanf(plan, "%d", &init[i]) != 1) return 2;
    if (fscanf(plan, "%d", &nrec) != 1) return 2;
    int *rec_fmu = calloc(nrec, sizeof *rec_fmu), *rec_out = calloc(nrec, sizeof *rec_out);
    for (int i = 0; i < nrec; i++) if (fscanf(plan, "%d %d", &rec_fmu[i], &rec_out[i]) != 2) return 2;
    fclose(plan);
    FILE *out = fopen(argv[2], "w");
    if (!out) { perror(argv[2]); return 2; }

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    for (int k = 0; k < nfmu; k++) {
        Fmu *f = &fmus[k];
        char uri[4200];
        if (open_fmu(f)) return 2;
        snprintf(uri, sizeof uri, "file://%s/resources", f->dir);
        f->c = f->instantiate(f->id, fmi2CoSimulation, f->guid, uri, &cb, fmi2False, fmi2True);
        if (!f->c) { fprintf(stderr, "%s: fmi2Instantiate failed\n", f->id); return 3; }
        CHECK(f->setup(f->c, fmi2False, 0.0, 0.0, fmi2True, stop), "fmi2SetupExperiment")
        CHECK(f->enter_init(f->c), "fmi2EnterInitializationMode")
    }
    for (int i = 0; i < ninit; i++) {
        Fmu *f = &fmus[init[i]];
        CHECK(f->get_real(f->c, f->out_vr, f->nout, f->out), "fmi2GetReal")
    }
    for (int sweep = 0; sweep <= nfmu; sweep++) {
        int changed = 0;
        for (int i = 0; i < ninit; i++) {
            Fmu *f = &fmus[init[i]];
            if (f->nin) {
                gather(fmus, f);
                if (!f->has_last || memcmp(f->in, f->last_in, f->nin * sizeof(double))) {
                    CHECK(f->set_real(f->c, f->in_vr, f->nin, f->in), "fmi2SetReal")
                    memcpy(f->last_in, f->in, f->nin * sizeof(double));
                    f->has_last = 1;
                }
            }
            CHECK(f->get_real(f->c, f->out_vr, f->nout, f->next_out), "fmi2GetReal")
            if (memcmp(f->next_out, f->out, f->nout * sizeof(double))) changed = 1;
            memcpy(f->out, f->next_out, f->nout * sizeof(double));
        }
        if (!changed) break;
    }
    for (int i = 0; i < ninit; i++) {
        Fmu *f = &fmus[init[i]];
        CHECK(f->exit_init(f->c), "fmi2ExitInitializationMode")
        CHECK(f->get_real(f->c, f->out_vr, f->nout, f->out), "fmi2GetReal")
    }
    for (int step = 0; step <= nsteps; step++) {
        for (int i = 0; i < nrec; i++)
            fprintf(out, i ? ",%.17g" : "%.17g", fmus[rec_fmu[i]].out[rec_out[i]]);
        fprintf(out, "\n");
        if (step == nsteps) break;
        double t = step * h;
        for (int k = 0; k < nfmu; k++) gather(fmus, &fmus[k]);
        for (int k = 0; k < nfmu; k++) {
            Fmu *f = &fmus[k];
            if (f->nin) CHECK(f->set_real(f->c, f->in_vr, f->nin, f->in), "fmi2SetReal")
            CHECK(f->do_step(f->c, t, h, fmi2True), "fmi2DoStep")
        }
        for (int k = 0; k < nfmu; k++) {
            Fmu *f = &fmus[k];
            CHECK(f->get_real(f->c, f->out_vr, f->nout, f->out), "fmi2GetReal")
        }
    }
    fclose(out);
    for (int k = 0; k < nfmu; k++) {
        fmus[k].terminate(fmus[k].c);
        fmus[k].free_instance(fmus[k].c);
    }
    return 0;   /* a normal exit: the libraries' destructors run */
}
