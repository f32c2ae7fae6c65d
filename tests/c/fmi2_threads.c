/*
 * A native host that instantiates several FMI 2.0 FMUs at the same moment, one thread each (a
 * barrier releases them together), before any Python runs in the process: what a tool that
 * sets up its FMUs in parallel does. It knows nothing of Python.
 *
 * usage: fmi2_threads UNZIPDIR MODEL_IDENTIFIER GUID [UNZIPDIR MODEL_IDENTIFIER GUID ...]
 * prints: "<model> instance" or "<model> NULL" per FMU, in the order given; the FMUs' log on
 * stderr ("[<model> status <s>] <message>"). Exit status 0 once every thread is back.
 */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi2Functions.h"

#define MAX_FMUS 16

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status s, fmi2String cat, fmi2String msg, ...)
{
    (void)env;
    (void)cat;
    va_list ap;
    va_start(ap, msg);
    flockfile(stderr);
    fprintf(stderr, "[%s status %d] ", name ? name : "?", s);
    vfprintf(stderr, msg, ap);
    fprintf(stderr, "\n");
    funlockfile(stderr);
    va_end(ap);
}

static pthread_barrier_t together;
static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

typedef struct {
    const char *dir, *id, *guid;
    void *lib;
    fmi2Component c;
    fmi2FreeInstanceTYPE *free_instance;
} Job;

static void *instantiate(void *arg)
{
    Job *j = arg;
    char path[4400], uri[4400];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", j->dir, j->id);
    snprintf(uri, sizeof uri, "file://%s/resources", j->dir);
    j->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    fmi2InstantiateTYPE *inst = j->lib ? (fmi2InstantiateTYPE *)dlsym(j->lib, "fmi2Instantiate") : NULL;
    j->free_instance = j->lib ? (fmi2FreeInstanceTYPE *)dlsym(j->lib, "fmi2FreeInstance") : NULL;
    if (!inst || !j->free_instance) fprintf(stderr, "%s: %s\n", path, j->lib ? "no fmi2 functions" : dlerror());
    pthread_barrier_wait(&together);
    if (inst) j->c = inst(j->id, fmi2CoSimulation, j->guid, uri, &callbacks, fmi2False, fmi2True);
    return NULL;
}

int main(int argc, char **argv)
{
    int n = (argc - 1) / 3;
    if (n < 1 || n > MAX_FMUS || argc != 1 + 3 * n) {
        fprintf(stderr, "usage: %s UNZIPDIR MODEL_IDENTIFIER GUID [...] (at most %d FMUs)\n", argv[0], MAX_FMUS);
        return 2;
    }
    pthread_t threads[MAX_FMUS];
    Job jobs[MAX_FMUS];
    pthread_barrier_init(&together, NULL, (unsigned)n);
    for (int i = 0; i < n; i++) {
        jobs[i] = (Job){argv[1 + 3 * i], argv[2 + 3 * i], argv[3 + 3 * i], NULL, NULL, NULL};
        pthread_create(&threads[i], NULL, instantiate, &jobs[i]);
    }
    for (int i = 0; i < n; i++) pthread_join(threads[i], NULL);
    for (int i = 0; i < n; i++) {
        printf("%s %s\n", jobs[i].id, jobs[i].c ? "instance" : "NULL");
        if (jobs[i].c) jobs[i].free_instance(jobs[i].c);
    }
    fflush(stdout);
    return 0;   /* a normal exit: the libraries' destructors run */
}
