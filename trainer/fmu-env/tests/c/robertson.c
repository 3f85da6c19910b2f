/* Robertson's chemical kinetics, the classic stiff ODE (eigenvalues from -0.04 to about -1e4 and below),
 * as an FMI 2.0 (or, with -DFMI3, 3.0) Model Exchange FMU:
 *
 *   dy1/dt = -0.04 y1 + 1e4 y2 y3 + u,  dy2/dt = 0.04 y1 - 1e4 y2 y3 - 3e7 y2^2,  dy3/dt = 3e7 y2^2
 *
 * Value references (Real): 0-2 y1-y3, 3-5 their derivatives, 6 u (input, a feed of y1), 7 reward = y3;
 * Integer 8 seed (unused: y(0) = (1, 0, 0)). */
#define NX 3
#define NZ 0
#define NR 8
#define STATES 0
#define DERIVATIVES 3
#define SEED_VR 8
#define GUID "{fmu-env-robertson}"
#ifdef FMI3
#include "me_fmi3.h"
#else
#include "me_fmi2.h"
#endif

static void model_defaults(Model *m) {
    m->r[0] = 1.0;
    m->r[1] = 0.0;
    m->r[2] = 0.0;
    m->r[6] = 0.0;
}

static void model_initialize(Model *m) {
    m->r[0] = 1.0;
    m->r[1] = 0.0;
    m->r[2] = 0.0;
}

static void model_derivatives(Model *m) {
    double y1 = m->r[0], y2 = m->r[1], y3 = m->r[2];
    m->r[3] = -0.04 * y1 + 1e4 * y2 * y3 + m->r[6];
    m->r[4] = 0.04 * y1 - 1e4 * y2 * y3 - 3e7 * y2 * y2;
    m->r[5] = 3e7 * y2 * y2;
    m->r[7] = y3;
}

static void model_indicators(Model *m, double z[]) { (void)m; (void)z; }

static void model_event(Model *m, Event *e) { (void)m; (void)e; }
