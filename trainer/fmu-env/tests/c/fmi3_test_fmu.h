/* What the FMI 3.0 test FMUs (first_order_fmi3.c, types_fmi3.c) share: the FMI 3.0 typedefs they need
 * (ABI of fmi3PlatformTypes.h and fmi3FunctionTypes.h), and setters/getters of types a model does not
 * have, which accept only empty requests. */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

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
