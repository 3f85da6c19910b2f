/* What the FMI 3.0 test FMUs (first_order_fmi3.c, types_fmi3.c) share: the FMI 3.0 typedefs they need
 * (ABI of fmi3PlatformTypes.h and fmi3FunctionTypes.h), the functions of an instance's life that do
 * not depend on the model, and setters/getters of types a model does not have, which accept only empty
 * requests. */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi3Instance;
typedef void *fmi3InstanceEnvironment;
typedef uint32_t fmi3ValueReference;
typedef double fmi3Float64;
typedef bool fmi3Boolean;
typedef const char *fmi3String;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef void (*fmi3LogMessageCallback)(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String);
typedef void (*fmi3IntermediateUpdateCallback)(fmi3InstanceEnvironment, fmi3Float64, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean, fmi3Boolean *, fmi3Float64 *);

#define EXPORT __attribute__((visibility("default")))

/* fmi3Get<T> or fmi3Set<T> (VALUES is `TYPE v[]` or `const TYPE v[]`) for a type without variables. */
#define EMPTY_REQUESTS_ONLY(NAME, VALUES)                                                                     \
    EXPORT fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n, VALUES, size_t nv) {    \
        (void)c; (void)vr; (void)v; (void)nv;                                                                \
        return n == 0 ? fmi3OK : fmi3Error;                                                                  \
    }

/* fmi3GetVersion, fmi3InstantiateCoSimulation (checking the token TOKEN; a MODEL set by DEFAULTS),
 * fmi3FreeInstance, fmi3EnterInitializationMode, fmi3Terminate and fmi3Reset (back to DEFAULTS). */
#define LIFECYCLE_FUNCTIONS(MODEL, DEFAULTS)                                                                 \
    EXPORT const char *fmi3GetVersion(void) { return "3.0"; }                                               \
    EXPORT fmi3Instance fmi3InstantiateCoSimulation(                                                        \
        fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible, fmi3Boolean logging_on, \
        fmi3Boolean event_mode_used, fmi3Boolean early_return_allowed, const fmi3ValueReference required[], \
        size_t n_required, fmi3InstanceEnvironment env, fmi3LogMessageCallback log,                          \
        fmi3IntermediateUpdateCallback intermediate) {                                                       \
        (void)name; (void)resources; (void)visible; (void)logging_on; (void)event_mode_used;                 \
        (void)early_return_allowed; (void)required; (void)n_required; (void)intermediate;                   \
        if (token == NULL || strcmp(token, TOKEN) != 0) {                                                    \
            if (log) log(env, fmi3Error, "error", "instantiation token mismatch");                           \
            return NULL;                                                                                     \
        }                                                                                                    \
        MODEL *m = calloc(1, sizeof(MODEL));                                                                 \
        if (m) DEFAULTS(m);                                                                                  \
        return m;                                                                                            \
    }                                                                                                        \
    EXPORT void fmi3FreeInstance(fmi3Instance c) { free(c); }                                               \
    EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_defined, fmi3Float64 tol, \
                                                  fmi3Float64 start, fmi3Boolean stop_defined,               \
                                                  fmi3Float64 stop) {                                        \
        (void)c; (void)tol_defined; (void)tol; (void)start; (void)stop_defined; (void)stop;                 \
        return fmi3OK;                                                                                       \
    }                                                                                                        \
    EXPORT fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }                             \
    EXPORT fmi3Status fmi3Reset(fmi3Instance c) { DEFAULTS(c); return fmi3OK; }

/* fmi3SetUInt64 for the model's one UInt64 variable: the `seed` field of MODEL, value reference VR. */
#define SEED_PARAMETER(MODEL, VR)                                                                            \
    EXPORT fmi3Status fmi3SetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,                 \
                                    const uint64_t v[], size_t nv) {                                         \
        MODEL *m = c;                                                                                        \
        if (n != nv) return fmi3Error;                                                                       \
        for (size_t i = 0; i < n; i++) {                                                                     \
            if (vr[i] != VR) return fmi3Error;                                                               \
            m->seed = v[i];                                                                                  \
        }                                                                                                    \
        return fmi3OK;                                                                                       \
    }

/* The Boolean getter and setter, and the Int32, Int64 and UInt32 setters, of a model with none. */
#define NO_BOOLEANS_NOR_OTHER_INTEGER_PARAMETERS                                                             \
    EMPTY_REQUESTS_ONLY(fmi3GetBoolean, fmi3Boolean v[])                                                     \
    EMPTY_REQUESTS_ONLY(fmi3SetBoolean, const fmi3Boolean v[])                                               \
    EMPTY_REQUESTS_ONLY(fmi3SetInt32, const int32_t v[])                                                     \
    EMPTY_REQUESTS_ONLY(fmi3SetInt64, const int64_t v[])                                                     \
    EMPTY_REQUESTS_ONLY(fmi3SetUInt32, const uint32_t v[])
