/* The contract between an fmu-env test model (bouncing_ball.c, time_events.c, robertson.c,
 * oscillator.c) and the FMI Model Exchange API over it (me_fmi2.h, or me_fmi3.h with -DFMI3).
 * Every real variable lives in m->r[] at its value reference; the continuous states are
 * r[STATES .. STATES + NX - 1], their derivatives r[DERIVATIVES .. DERIVATIVES + NX - 1]; one
 * integer parameter `seed` has value reference SEED_VR. The model file defines NX, NZ, NR, STATES,
 * DERIVATIVES, SEED_VR, GUID (FMI 2.0 GUID, FMI 3.0 instantiation token) and:
 *
 *   static void model_defaults(Model *m);                  start values (instantiate, reset)
 *   static void model_initialize(Model *m);                initial states (exit initialisation)
 *   static void model_derivatives(Model *m);               r[DERIVATIVES + i] and outputs from t, r
 *   static void model_indicators(Model *m, double z[]);   the NZ event indicators
 *   static void model_event(Model *m, Event *e);          one event iteration (may change states) */
typedef struct {
    double t;
    double r[NR];
    int seed;
    int in_event_mode;
} Model;

/* What one event iteration reports (fmi2EventInfo's meaning). */
typedef struct {
    int again, terminate, states_changed, next_time_defined;
    double next_time;
} Event;

static void model_defaults(Model *m);
static void model_initialize(Model *m);
static void model_derivatives(Model *m);
static void model_indicators(Model *m, double z[]);
static void model_event(Model *m, Event *e);

