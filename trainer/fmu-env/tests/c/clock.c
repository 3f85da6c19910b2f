/* A model without continuous states but with a state event on time, as an FMI 2.0 Model Exchange FMU:
 * the indicator z = t - (first + ticks * period) crosses zero at first, first + period, ...; each
 * crossing counts a tick. Value references (Real): 0 u (input, unused), 1 reward = ticks, 2 ticks,
 * 3 first (0.55), 4 period (0.5); Integer 5 seed (unused). */
#define NX 0
#define NZ 1
#define NR 5
#define STATES 0
#define DERIVATIVES 0
#define SEED_VR 5
#define GUID "{fmu-env-clock}"
#ifdef FMI3
#include "me_fmi3.h"
#else
#include "me_fmi2.h"
#endif

#define TICKS m->r[2]
#define FIRST m->r[3]
#define PERIOD m->r[4]

static void model_defaults(Model *m) {
    m->r[0] = 0.0;
    TICKS = 0.0;
    FIRST = 0.55;
    PERIOD = 0.5;
}

static void model_initialize(Model *m) { TICKS = 0.0; }

static void model_derivatives(Model *m) { m->r[1] = TICKS; }

static void model_indicators(Model *m, double z[]) { z[0] = m->t - (FIRST + TICKS * PERIOD); }

static void model_event(Model *m, Event *e) {
    (void)e;
    if (m->t >= FIRST + TICKS * PERIOD) TICKS += 1.0;
}
