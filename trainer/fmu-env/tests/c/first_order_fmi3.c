/* The first-order lag of first_order_fmi2.c as an FMI 3.0 co-simulation FMU, for fmu-env's tests.
 *
 *   x(t + h) = u + (x(t) - u) * exp(-h / tau)
 *
 * Value references: 0 u (Float64 input, min -3, max 1), 1 x (Float64 output), 6 tau (Float64 parameter),
 * 7 seed (UInt64 parameter: x0 = (seed mod 1000)/1000 - 0.5). It has no reward output: its
 * resources/rl_binding.toml gives the reward as an expression. fmi3DoStep asks to terminate the
 * simulation (terminateSimulation = true) once x < -2.5.
 *
 * The FMI 3.0 typedefs come from fmi3_test_fmu.h. */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_test_fmu.h"

#define TOKEN "{fmu-env-first-order-3}"

typedef struct {
    double u, x, tau;
    uint64_t seed;
} Model;

static void defaults(Model *m) {
    m->u = 0.0;
    m->x = 0.0;
    m->tau = 1.0;
    m->seed = 0;
}

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

EXPORT fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
                                                fmi3Boolean visible, fmi3Boolean logging_on,
                                                fmi3Boolean event_mode_used, fmi3Boolean early_return_allowed,
                                                const fmi3ValueReference required[], size_t n_required,
                                                fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                                fmi3IntermediateUpdateCallback intermediate) {
    (void)name; (void)resources; (void)visible; (void)logging_on; (void)event_mode_used;
    (void)early_return_allowed; (void)required; (void)n_required; (void)intermediate;
    if (token == NULL || strcmp(token, TOKEN) != 0) {
        if (log) log(env, fmi3Error, "error", "instantiation token mismatch");
        return NULL;
    }
    Model *m = calloc(1, sizeof(Model));
    if (m) defaults(m);
    return m;
}

EXPORT void fmi3FreeInstance(fmi3Instance c) { free(c); }
EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_defined, fmi3Float64 tol,
                                              fmi3Float64 start, fmi3Boolean stop_defined, fmi3Float64 stop) {
    (void)c; (void)tol_defined; (void)tol; (void)start; (void)stop_defined; (void)stop;
    return fmi3OK;
}
EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Model *m = c;
    m->x = (double)(m->seed % 1000u) / 1000.0 - 0.5;
    return fmi3OK;
}
EXPORT fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }
EXPORT fmi3Status fmi3Reset(fmi3Instance c) { defaults(c); return fmi3OK; }

EXPORT fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Model *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = m->u; break;
        case 1: v[i] = m->x; break;
        case 6: v[i] = m->tau; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}
EXPORT fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[],
                                 size_t nv) {
    Model *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: m->u = v[i]; break;
        case 6: m->tau = v[i]; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}
EXPORT fmi3Status fmi3SetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const uint64_t v[], size_t nv) {
    Model *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 7) return fmi3Error;
        m->seed = v[i];
    }
    return fmi3OK;
}
/* No Boolean, Int32, Int64 or UInt32 variables: these accept only empty requests. */
EMPTY_REQUESTS_ONLY(fmi3GetBoolean, fmi3Boolean v[])
EMPTY_REQUESTS_ONLY(fmi3SetBoolean, const fmi3Boolean v[])
EMPTY_REQUESTS_ONLY(fmi3SetInt32, const int32_t v[])
EMPTY_REQUESTS_ONLY(fmi3SetInt64, const int64_t v[])
EMPTY_REQUESTS_ONLY(fmi3SetUInt32, const uint32_t v[])

EXPORT fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_state_prior,
                             fmi3Boolean *event_handling_needed, fmi3Boolean *terminate, fmi3Boolean *early_return,
                             fmi3Float64 *last_successful_time) {
    Model *m = c;
    (void)no_set_state_prior;
    m->x = m->u + (m->x - m->u) * exp(-h / m->tau);
    *event_handling_needed = false;
    *early_return = false;
    *terminate = m->x < -2.5;
    *last_successful_time = t + h;
    return fmi3OK;
}
