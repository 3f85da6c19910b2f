/* FMI 2.0 Model Exchange for fmu-env's test models: the API over a model of me_model.h.
 * The FMI 2.0 typedefs come from fmi2_types.h; the event info struct, which only ME has, is here. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_types.h"

typedef struct {
    fmi2Boolean newDiscreteStatesNeeded;
    fmi2Boolean terminateSimulation;
    fmi2Boolean nominalsOfContinuousStatesChanged;
    fmi2Boolean valuesOfContinuousStatesChanged;
    fmi2Boolean nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;

#include "me_model.h"

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean logging_on) {
    (void)resources; (void)visible; (void)logging_on;
    if (type != fmi2ModelExchange || guid == NULL || strcmp(guid, GUID) != 0) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "error",
                              "model exchange only, GUID %s", GUID);
        return NULL;
    }
    Model *m = calloc(1, sizeof(Model));
    if (m) model_defaults(m);
    return m;
}

EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stop_defined, fmi2Real stop) {
    Model *m = c;
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    m->t = start;
    return fmi2OK;
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = c;
    model_initialize(m);
    m->in_event_mode = 1;
    return fmi2OK;
}
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    Model *m = c;
    memset(m, 0, sizeof(Model));
    model_defaults(m);
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Model *m = c;
    model_derivatives(m);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NR) return fmi2Error;
        value[i] = m->r[vr[i]];
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NR) return fmi2Error;
        m->r[vr[i]] = value[i];
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != SEED_VR) return fmi2Error;
        value[i] = m->seed;
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != SEED_VR) return fmi2Error;
        m->seed = value[i];
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    (void)c; (void)vr; (void)value;
    return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    (void)c; (void)vr; (void)value;
    return n == 0 ? fmi2OK : fmi2Error;
}

EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ((Model *)c)->in_event_mode = 1;
    return fmi2OK;
}
EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Model *m = c;
    Event e = {0, 0, 0, 0, 0.0};
    model_event(m, &e);
    info->newDiscreteStatesNeeded = e.again;
    info->terminateSimulation = e.terminate;
    info->nominalsOfContinuousStatesChanged = 0;
    info->valuesOfContinuousStatesChanged = e.states_changed;
    info->nextEventTimeDefined = e.next_time_defined;
    info->nextEventTime = e.next_time;
    return fmi2OK;
}
EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ((Model *)c)->in_event_mode = 0;
    return fmi2OK;
}
EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_prior, fmi2Boolean *enter_event,
                                              fmi2Boolean *terminate) {
    (void)c; (void)no_prior;
    *enter_event = 0;
    *terminate = 0;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    ((Model *)c)->t = t;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Model *m = c;
    if (nx != NX) return fmi2Error;
    for (size_t i = 0; i < nx; i++) m->r[STATES + i] = x[i];
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Model *m = c;
    if (nx != NX) return fmi2Error;
    for (size_t i = 0; i < nx; i++) x[i] = m->r[STATES + i];
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Model *m = c;
    if (nx != NX) return fmi2Error;
    model_derivatives(m);
    for (size_t i = 0; i < nx; i++) dx[i] = m->r[DERIVATIVES + i];
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    if (nz != NZ) return fmi2Error;
    if (nz > 0) model_indicators(c, z);
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominal[], size_t nx) {
    (void)c;
    if (nx != NX) return fmi2Error;
    for (size_t i = 0; i < nx; i++) nominal[i] = 1.0;
    return fmi2OK;
}

/* What FMPy binds besides (it loads every FMI 2.0 function): refused, never called by fmu-env. */
#pragma GCC diagnostic ignored "-Wunused-parameter"
#define REFUSED(NAME, ...)                       \
    EXPORT fmi2Status NAME(fmi2Component c, __VA_ARGS__) { \
        (void)c;                                 \
        return fmi2Error;                        \
    }
REFUSED(fmi2GetString, const fmi2ValueReference vr[], size_t n, fmi2String value[])
REFUSED(fmi2SetString, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
REFUSED(fmi2GetFMUstate, fmi2FMUstate *state)
REFUSED(fmi2SetFMUstate, fmi2FMUstate state)
REFUSED(fmi2FreeFMUstate, fmi2FMUstate *state)
REFUSED(fmi2SerializedFMUstateSize, fmi2FMUstate state, size_t *size)
REFUSED(fmi2SerializeFMUstate, fmi2FMUstate state, char serialized[], size_t size)
REFUSED(fmi2DeSerializeFMUstate, const char serialized[], size_t size, fmi2FMUstate *state)
REFUSED(fmi2GetDirectionalDerivative, const fmi2ValueReference unknown[], size_t n_unknown,
        const fmi2ValueReference known[], size_t n_known, const fmi2Real dv_known[], fmi2Real dv_unknown[])
