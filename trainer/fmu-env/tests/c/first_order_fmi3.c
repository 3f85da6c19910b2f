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

LIFECYCLE_FUNCTIONS(Model, defaults)

EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Model *m = c;
    m->x = (double)(m->seed % 1000u) / 1000.0 - 0.5;
    return fmi3OK;
}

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
SEED_PARAMETER(Model, 7)
/* No Boolean variables, no Int32, Int64 or UInt32 parameters. */
NO_BOOLEANS_NOR_OTHER_INTEGER_PARAMETERS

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
