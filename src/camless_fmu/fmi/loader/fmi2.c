/*
 * The FMI 2.0 functions of the loader (loader.h): fmi2Instantiate puts a Python into the
 * process and loads pythonfmu's library; every other function is that library's. The set
 * exported is the set pythonfmu 0.7 exports (tests/test_loader.py compares them).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "loader.h"

/* X(name, parameters, arguments) for each function passed on as it is */
#define FORWARDED(X) \
    X(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[]), (c, loggingOn, nCategories, categories)) \
    X(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime), (c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)) \
    X(fmi2EnterInitializationMode, (fmi2Component c), (c)) \
    X(fmi2ExitInitializationMode, (fmi2Component c), (c)) \
    X(fmi2Terminate, (fmi2Component c), (c)) \
    X(fmi2Reset, (fmi2Component c), (c)) \
    X(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]), (c, vr, nvr, value)) \
    X(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]), (c, vr, nvr, value)) \
    X(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]), (c, vr, nvr, value)) \
    X(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]), (c, vr, nvr, value)) \
    X(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]), (c, vr, nvr, value)) \
    X(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]), (c, vr, nvr, value)) \
    X(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]), (c, vr, nvr, value)) \
    X(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]), (c, vr, nvr, value)) \
    X(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *FMUstate), (c, FMUstate)) \
    X(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate FMUstate), (c, FMUstate)) \
    X(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *FMUstate), (c, FMUstate)) \
    X(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate FMUstate, size_t *size), (c, FMUstate, size)) \
    X(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size), (c, FMUstate, serializedState, size)) \
    X(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate), (c, serializedState, size, FMUstate)) \
    X(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]), (c, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown)) \
    X(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], const fmi2Real value[]), (c, vr, nvr, order, value)) \
    X(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[]), (c, vr, nvr, order, value)) \
    X(fmi2DoStep, (fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint), (c, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint)) \
    X(fmi2CancelStep, (fmi2Component c), (c)) \
    X(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *value), (c, s, value)) \
    X(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Real *value), (c, s, value)) \
    X(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *value), (c, s, value)) \
    X(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value), (c, s, value)) \
    X(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *value), (c, s, value))

#define POINTER(name, params, args) static name##TYPE *p_##name;
FORWARDED(POINTER)
static fmi2InstantiateTYPE *p_fmi2Instantiate;
static fmi2FreeInstanceTYPE *p_fmi2FreeInstance;

static const char *bind(void *lib)
{
#define LOOKUP(name, params, args) \
    if (!(*(void **)&p_##name = library_symbol(lib, #name))) return #name;
    FORWARDED(LOOKUP)
    LOOKUP(fmi2Instantiate, , )
    LOOKUP(fmi2FreeInstance, , )
    return NULL;
}

/* (an instance exists only once pythonfmu's library is loaded: the pointers are set) */
#define FORWARD(name, params, args) \
    fmi2Status name params { return p_##name ? p_##name args : fmi2Error; }
FORWARDED(FORWARD)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

struct host {
    const char *name;
    const fmi2CallbackFunctions *functions;
};

static void log_to_host(void *ctx, int status, const char *message)
{
    struct host *h = ctx;
    static const char *category[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError"};
    /* the message is a format string: a % in a path is written as %% */
    size_t n = strlen(message);
    char *format = malloc(2 * n + 1), *o = format;
    if (!format) return;
    for (const char *s = message; *s; s++) {
        if (*s == '%') *o++ = '%';
        *o++ = *s;
    }
    *o = '\0';
    if (h->functions && h->functions->logger)
        h->functions->logger(h->functions->componentEnvironment, h->name ? h->name : "", (fmi2Status)status,
                             category[status], format);
    else
        fprintf(stderr, "%s: %s\n", h->name ? h->name : "FMU", message);
    free(format);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    struct host h = {instanceName, functions};
    char *resources = path_from_uri(fmuResourceLocation);
    void *lib = load_pythonfmu(resources, bind, log_to_host, &h, loggingOn);
    free(resources);
    if (!lib) return NULL;
    return p_fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn);
}

void fmi2FreeInstance(fmi2Component c)
{
    if (p_fmi2FreeInstance && c) p_fmi2FreeInstance(c);
}
