/* A lightly damped spring-mass oscillator pushed by a force, with a wall it bounces off, as an FMI 2.0
 * Model Exchange FMU: the model a controller learns on.
 *
 *   dx/dt = v,  dv/dt = 2 u - k x - c v;  when x <= wall with v < 0: v := -0.5 v
 *
 * Value references (Real): 0 x, 1 v, 2 der(x), 3 der(v), 4 k, 5 c, 6 wall, 7 u (input, the force, in [-1, 1]),
 * 8 reward = -(x^2 + 0.1 v^2 + 0.01 u^2); Integer 9 seed: x(0) = 2 frac(0.618034 seed) - 1 (consecutive seeds
 * spread over [-1, 1]), v(0) = 0. */
#define NX 2
#define NZ 1
#define NR 9
#define STATES 0
#define DERIVATIVES 2
#define SEED_VR 9
#define GUID "{fmu-env-oscillator}"
#ifdef FMI3
#include "me_fmi3.h"
#else
#include "me_fmi2.h"
#endif

#define X m->r[0]
#define V m->r[1]
#define WALL m->r[6]
#define U m->r[7]

static void model_defaults(Model *m) {
    X = 0.0;
    V = 0.0;
    m->r[4] = 4.0;
    m->r[5] = 0.1;
    WALL = -1.5;
    U = 0.0;
}

static void model_initialize(Model *m) {
    double golden = 0.6180339887498949 * (double)(unsigned)m->seed;
    X = 2.0 * (golden - floor(golden)) - 1.0;
    V = 0.0;
}

static void model_derivatives(Model *m) {
    m->r[2] = V;
    m->r[3] = 2.0 * U - m->r[4] * X - m->r[5] * V;
    m->r[8] = -(X * X + 0.1 * V * V + 0.01 * U * U);
}

static void model_indicators(Model *m, double z[]) { z[0] = X - WALL; }

static void model_event(Model *m, Event *e) {
    if (X <= WALL && V < 0.0) {
        V = -0.5 * V;
        e->states_changed = 1;
    }
}
