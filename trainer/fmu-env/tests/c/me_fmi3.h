/* FMI 3.0 Model Exchange for fmu-env's test models: the API over a model of me_model.h, its
 * `seed` a UInt64 parameter. The typedefs and the empty typed accessors come from fmi3_test_fmu.h. */
#include <float.h>
#include <math.h>

#include "fmi3_test_fmu.h"
#include "me_model.h"

#define TOKEN GUID

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                                 fmi3Boolean visible, fmi3Boolean logging_on,
                                                 fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name; (void)resources; (void)visible; (void)logging_on;
    if (token == NULL || strcmp(token, TOKEN) != 0) {
        if (log) log(env, fmi3Error, "error", "instantiation token mismatch");
        return NULL;
    }
    Model *m = calloc(1, sizeof(Model));
    if (m) model_defaults(m);
    return m;
}
EXPORT void fmi3FreeInstance(fmi3Instance c) { free(c); }
EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_defined, fmi3Float64 tol,
                                              fmi3Float64 start, fmi3Boolean stop_defined, fmi3Float64 stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((Model *)c)->t = start;
    return fmi3OK;
}
EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Model *m = c;
    model_initialize(m);
    m->in_event_mode = 1;
    return fmi3OK;
}
EXPORT fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }
EXPORT fmi3Status fmi3Reset(fmi3Instance c) {
    memset(c, 0, sizeof(Model));
    model_defaults(c);
    return fmi3OK;
}

EXPORT fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Model *m = c;
    if (n != nv) return fmi3Error;
    model_derivatives(m);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NR) return fmi3Error;
        v[i] = m->r[vr[i]];
    }
    return fmi3OK;
}
EXPORT fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[],
                                 size_t nv) {
    Model *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NR) return fmi3Error;
        m->r[vr[i]] = v[i];
    }
    return fmi3OK;
}
SEED_PARAMETER(Model, SEED_VR)
NO_BOOLEANS_NOR_OTHER_INTEGER_PARAMETERS

EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    ((Model *)c)->in_event_mode = 1;
    return fmi3OK;
}
EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *again, fmi3Boolean *terminate,
                                           fmi3Boolean *nominals_changed, fmi3Boolean *states_changed,
                                           fmi3Boolean *next_time_defined, fmi3Float64 *next_time) {
    Event e = {0, 0, 0, 0, 0.0};
    model_event(c, &e);
    *again = e.again;
    *terminate = e.terminate;
    *nominals_changed = false;
    *states_changed = e.states_changed;
    *next_time_defined = e.next_time_defined;
    *next_time = e.next_time;
    return fmi3OK;
}
EXPORT fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    ((Model *)c)->in_event_mode = 0;
    return fmi3OK;
}
EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean no_prior, fmi3Boolean *enter_event,
                                              fmi3Boolean *terminate) {
    (void)c; (void)no_prior;
    *enter_event = false;
    *terminate = false;
    return fmi3OK;
}
EXPORT fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) {
    ((Model *)c)->t = t;
    return fmi3OK;
}
EXPORT fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    Model *m = c;
    if (nx != NX) return fmi3Error;
    for (size_t i = 0; i < nx; i++) m->r[STATES + i] = x[i];
    return fmi3OK;
}
EXPORT fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    Model *m = c;
    if (nx != NX) return fmi3Error;
    for (size_t i = 0; i < nx; i++) x[i] = m->r[STATES + i];
    return fmi3OK;
}
EXPORT fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t nx) {
    Model *m = c;
    if (nx != NX) return fmi3Error;
    model_derivatives(m);
    for (size_t i = 0; i < nx; i++) dx[i] = m->r[DERIVATIVES + i];
    return fmi3OK;
}
EXPORT fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t nz) {
    if (nz != NZ) return fmi3Error;
    if (nz > 0) model_indicators(c, z);
    return fmi3OK;
}
EXPORT fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominal[], size_t nx) {
    (void)c;
    if (nx != NX) return fmi3Error;
    for (size_t i = 0; i < nx; i++) nominal[i] = 1.0;
    return fmi3OK;
}
EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    (void)c;
    *n = NZ;
    return fmi3OK;
}
EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    (void)c;
    *n = NX;
    return fmi3OK;
}
