/* A first-order lag as an FMI 2.0 co-simulation slave, for fmu-env's tests.
 *
 *   dx/dt = (u - x) / tau,  integrated exactly over each communication step:
 *   x(t + h) = u + (x(t) - u) * exp(-h / tau)
 *
 * Value references: 0 u (input, min -3, max 1), 1 x, 2 y = 2x, 3 reward = -x^2,
 * 4 terminated = (x < -2.5) (Boolean), 5 last_comm_point (local: the last currentCommunicationPoint
 * passed to fmi2DoStep), 6 tau (parameter), 7 seed (Integer parameter: x0 = (seed mod 1000)/1000 - 0.5).
 *
 * Compile-time switches make the broken variants of the bad-input corpus:
 *   GUID="..."        the GUID the binary accepts (default below)
 *   STEP_ERROR_AT=k   fmi2DoStep returns fmi2Error on the k-th step after initialisation
 *   NAN_AT=k          outputs become NaN from the k-th step on
 *   REFUSE_RESET      fmi2Reset returns fmi2Error
 *   NO_DOSTEP         the binary does not export fmi2DoStep
 *
 * The FMI 2.0 typedefs come from fmi2_types.h (shared with me_fmi2.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#ifndef GUID
#define GUID "{fmu-env-first-order-2}"
#endif

#include "fmi2_types.h"

typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef struct {
    double u, x, last_comm_point, tau;
    int seed;
    long steps;
} Model;

static void defaults(Model *m) {
    m->u = 0.0;
    m->x = 0.0;
    m->last_comm_point = -1.0;
    m->tau = 1.0;
    m->seed = 0;
    m->steps = 0;
}

static double nan_if_broken(const Model *m, double v) {
#ifdef NAN_AT
    if (m->steps >= NAN_AT) return NAN;
#endif
    (void)m;
    return v;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean logging_on) {
    (void)resources; (void)visible; (void)logging_on;
    if (type != fmi2CoSimulation || guid == NULL || strcmp(guid, GUID) != 0) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "error",
                              "GUID mismatch: the binary expects %s", GUID);
        return NULL;
    }
    Model *m = calloc(1, sizeof(Model));
    if (m) defaults(m);
    return m;
}

EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stop_defined, fmi2Real stop) {
    (void)c; (void)tol_defined; (void)tol; (void)start; (void)stop_defined; (void)stop;
    return fmi2OK;
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = c;
    m->x = (double)((unsigned)m->seed % 1000u) / 1000.0 - 0.5;
    return fmi2OK;
}
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) {
#ifdef REFUSE_RESET
    (void)c;
    return fmi2Error;
#else
    defaults(c);
    return fmi2OK;
#endif
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: value[i] = m->u; break;
        case 1: value[i] = nan_if_broken(m, m->x); break;
        case 2: value[i] = nan_if_broken(m, 2.0 * m->x); break;
        case 3: value[i] = nan_if_broken(m, -m->x * m->x); break;
        case 5: value[i] = m->last_comm_point; break;
        case 6: value[i] = m->tau; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: m->u = value[i]; break;
        case 6: m->tau = value[i]; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 7) return fmi2Error;
        value[i] = m->seed;
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 7) return fmi2Error;
        m->seed = value[i];
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    Model *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 4) return fmi2Error;
        value[i] = m->x < -2.5;
    }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    (void)c; (void)vr; (void)value;
    return n == 0 ? fmi2OK : fmi2Error;
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, fmi2StatusKind kind, fmi2Boolean *value) {
    (void)c; (void)kind;
    *value = 0;
    return fmi2OK;
}

#ifndef NO_DOSTEP
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean new_step) {
    Model *m = c;
    (void)new_step;
    m->steps += 1;
#ifdef STEP_ERROR_AT
    if (m->steps == STEP_ERROR_AT) return fmi2Error;
#endif
    m->x = m->u + (m->x - m->u) * exp(-h / m->tau);
    m->last_comm_point = t;
    return fmi2OK;
}
#endif
