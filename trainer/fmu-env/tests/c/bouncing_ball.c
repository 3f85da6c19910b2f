/* A bouncing ball as an FMI 2.0 (or, with -DFMI3, 3.0) Model Exchange FMU, after the Modelica Reference FMUs' BouncingBall:
 *
 *   dh/dt = v,  dv/dt = -g + u;  when h <= 0 with v < 0: v := -e v, and below v_min the ball rests (h = v = 0)
 *
 * State events on the indicator z = h. Value references (Real): 0 h, 1 v, 2 der(h), 3 der(v), 4 g, 5 e,
 * 6 v_min, 7 u (input, an extra acceleration), 8 reward = -|h - 1|; Integer 9 seed: h(0) = 1 + (seed mod 1000) / 1000.
 *
 * Compile-time switch: EVENT_LOOP  the event iteration never converges (newDiscreteStatesNeeded stays true). */
#define NX 2
#define NZ 1
#define NR 9
#define STATES 0
#define DERIVATIVES 2
#define SEED_VR 9
#define GUID "{fmu-env-bouncing-ball}"
#ifdef FMI3
#include "me_fmi3.h"
#else
#include "me_fmi2.h"
#endif

#define H m->r[0]
#define V m->r[1]
#define G m->r[4]
#define E m->r[5]
#define V_MIN m->r[6]
#define U m->r[7]

static void model_defaults(Model *m) {
    H = 1.0;
    V = 0.0;
    G = 9.81;
    E = 0.7;
    V_MIN = 0.1;
    U = 0.0;
}

static void model_initialize(Model *m) {
    H = 1.0 + (double)((unsigned)m->seed % 1000u) / 1000.0;
    V = 0.0;
}

static void model_derivatives(Model *m) {
    int resting = H == 0.0 && V == 0.0;
    m->r[2] = V;
    m->r[3] = resting ? 0.0 : -G + U;
    m->r[8] = -fabs(H - 1.0);
}

static void model_indicators(Model *m, double z[]) { z[0] = (H == 0.0 && V == 0.0) ? 1.0 : H; }

static void model_event(Model *m, Event *e) {
#ifdef EVENT_LOOP
    e->again = 1;
    return;
#endif
    if (H <= 0.0 && V < 0.0) {
        H = DBL_MIN;
        V = -E * V;
        if (V < V_MIN) {
            H = 0.0;
            V = 0.0;
        }
        e->states_changed = 1;
    }
}
