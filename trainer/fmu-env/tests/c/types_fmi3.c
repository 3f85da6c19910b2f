/* An FMI 3.0 co-simulation FMU with a variable of each type fmu-env binds, for its tests.
 *
 *   x(t + h) = x(t) + h * (u[0] + 2 u[1] + f)
 *
 * Value references (see types_description() in tests/common/mod.rs):
 *   0 u       Float64[n] input (n = structural parameter 15, 2), min -1, max 1, start "0.5 -0.5"
 *   1 f       Float32 input, min -2, max 2
 *   2 x       Float64 output;  3 x32 Float32 output = (float)x
 *   4 i8 = floor(10 x), 5 i16 = floor(100 x), 6 i32 = floor(1000 x), 7 i64 = -steps * 1000000007
 *   8 u8 = steps mod 256, 9 u16 = 300 steps mod 65536, 10 u32 = 70000 steps, 11 u64 = 2^53 + 1 + steps
 *   12 xs     Float64[3] output = (x, 2x, 3x)
 *   13 reward Float64 output = -x^2
 *   14 seed   UInt64 parameter: x0 = (seed mod 1000)/1000 - 0.5
 *   15 n      UInt64 structural parameter, 2
 *   16 f_seen Float64 output: the f last set;  17 u_seen Float64[2] output: the u last set
 *
 * The FMI 3.0 typedefs come from fmi3_test_fmu.h. */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_test_fmu.h"

#define TOKEN "{fmu-env-types-3}"

typedef struct {
    double u[2], x;
    float f;
    uint64_t seed, steps;
} Model;

static void defaults(Model *m) {
    memset(m, 0, sizeof *m);
    m->u[0] = 0.5;
    m->u[1] = -0.5;
}

LIFECYCLE_FUNCTIONS(Model, defaults)

EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Model *m = c;
    m->x = (double)(m->seed % 1000u) / 1000.0 - 0.5;
    return fmi3OK;
}

/* Writes variable vr's elements at v[*k], advancing *k; false for an unknown vr or too small a buffer. */
static bool float64s(const Model *m, fmi3ValueReference vr, fmi3Float64 v[], size_t nv, size_t *k) {
    double one[3];
    size_t n = 1;
    switch (vr) {
    case 0: one[0] = m->u[0]; one[1] = m->u[1]; n = 2; break;
    case 2: one[0] = m->x; break;
    case 12: one[0] = m->x; one[1] = 2 * m->x; one[2] = 3 * m->x; n = 3; break;
    case 13: one[0] = -m->x * m->x; break;
    case 16: one[0] = m->f; break;
    case 17: one[0] = m->u[0]; one[1] = m->u[1]; n = 2; break;
    default: return false;
    }
    if (*k + n > nv) return false;
    for (size_t i = 0; i < n; i++) v[(*k)++] = one[i];
    return true;
}

EXPORT fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    size_t k = 0;
    for (size_t i = 0; i < n; i++)
        if (!float64s(c, vr[i], v, nv, &k)) return fmi3Error;
    return k == nv ? fmi3OK : fmi3Error;
}
EXPORT fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[],
                                 size_t nv) {
    Model *m = c;
    if (n != 1 || vr[0] != 0 || nv != 2) return fmi3Error;
    m->u[0] = v[0];
    m->u[1] = v[1];
    return fmi3OK;
}
EXPORT fmi3Status fmi3GetFloat32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, float v[], size_t nv) {
    Model *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1) v[i] = m->f;
        else if (vr[i] == 3) v[i] = (float)m->x;
        else return fmi3Error;
    }
    return fmi3OK;
}
EXPORT fmi3Status fmi3SetFloat32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const float v[], size_t nv) {
    Model *m = c;
    if (n != 1 || vr[0] != 1 || nv != 1) return fmi3Error;
    m->f = v[0];
    return fmi3OK;
}

/* One getter per integer type: each has one variable, of value reference VR, whose value is EXPR. */
#define INTEGER_GETTER(NAME, TYPE, VR, EXPR)                                                                  \
    EXPORT fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n, TYPE v[], size_t nv) {   \
        Model *m = c;                                                                                        \
        if (n != nv) return fmi3Error;                                                                       \
        for (size_t i = 0; i < n; i++) {                                                                     \
            if (vr[i] != VR) return fmi3Error;                                                               \
            v[i] = (TYPE)(EXPR);                                                                             \
        }                                                                                                    \
        return fmi3OK;                                                                                       \
    }
INTEGER_GETTER(fmi3GetInt8, int8_t, 4, floor(10 * m->x))
INTEGER_GETTER(fmi3GetInt16, int16_t, 5, floor(100 * m->x))
INTEGER_GETTER(fmi3GetInt32, int32_t, 6, floor(1000 * m->x))
INTEGER_GETTER(fmi3GetInt64, int64_t, 7, -(int64_t)m->steps * 1000000007)
INTEGER_GETTER(fmi3GetUInt8, uint8_t, 8, m->steps % 256)
INTEGER_GETTER(fmi3GetUInt16, uint16_t, 9, (300 * m->steps) % 65536)
INTEGER_GETTER(fmi3GetUInt32, uint32_t, 10, 70000 * m->steps)
INTEGER_GETTER(fmi3GetUInt64, uint64_t, 11, (UINT64_C(1) << 53) + 1 + m->steps)

SEED_PARAMETER(Model, 14)
/* No Boolean variables, no Int32, Int64 or UInt32 parameters. */
NO_BOOLEANS_NOR_OTHER_INTEGER_PARAMETERS

EXPORT fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_state_prior,
                             fmi3Boolean *event_handling_needed, fmi3Boolean *terminate, fmi3Boolean *early_return,
                             fmi3Float64 *last_successful_time) {
    Model *m = c;
    (void)no_set_state_prior;
    m->x += h * (m->u[0] + 2 * m->u[1] + m->f);
    m->steps += 1;
    *event_handling_needed = false;
    *early_return = false;
    *terminate = false;
    *last_successful_time = t + h;
    return fmi3OK;
}
