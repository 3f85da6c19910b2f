/* A first-order lag driven by a level that switches sign at time events, as an FMI 2.0 (or, with -DFMI3, 3.0) Model Exchange FMU:
 *
 *   dx/dt = a - x + u,  a := -a at t = k * period (k = 1, 2, ...; nextEventTime announces each)
 *
 * Value references (Real): 0 x, 1 der(x), 2 a, 3 u (input), 4 reward = -x^2, 5 events (time events so far),
 * 6 period (parameter); Integer 7 seed: x(0) = (seed mod 1000) / 1000 - 0.5.
 *
 * Compile-time switches make broken variants:
 *   NAN_DERIVATIVES  der(x) is NaN from t = 0.5 on
 *   BLOWUP           dx/dt = x^2 from x(0) = 2: x is infinite at t = 0.5, no solver reaches a step end past it */
#define NX 1
#define NZ 0
#define NR 7
#define STATES 0
#define DERIVATIVES 1
#define SEED_VR 7
#define GUID "{fmu-env-time-events}"
#ifdef FMI3
#include "me_fmi3.h"
#else
#include "me_fmi2.h"
#endif

#define X m->r[0]
#define A m->r[2]
#define U m->r[3]
#define EVENTS m->r[5]
#define PERIOD m->r[6]

static void model_defaults(Model *m) {
    X = 0.0;
    A = 1.0;
    U = 0.0;
    EVENTS = 0.0;
    PERIOD = 0.37;
}

static void model_initialize(Model *m) {
#ifdef BLOWUP
    X = 2.0;
#else
    X = (double)((unsigned)m->seed % 1000u) / 1000.0 - 0.5;
#endif
    A = 1.0;
    EVENTS = 0.0;
}

static void model_derivatives(Model *m) {
#if defined(BLOWUP)
    m->r[1] = X * X;
#elif defined(NAN_DERIVATIVES)
    m->r[1] = m->t >= 0.5 ? NAN : A - X + U;
#else
    m->r[1] = A - X + U;
#endif
    m->r[4] = -X * X;
}

static void model_indicators(Model *m, double z[]) { (void)m; (void)z; }

static void model_event(Model *m, Event *e) {
    double next = (EVENTS + 1.0) * PERIOD;
    if (m->t >= next - 1e-12) {
        A = -A;
        EVENTS += 1.0;
        next = (EVENTS + 1.0) * PERIOD;
    }
    e->next_time_defined = 1;
    e->next_time = next;
}
