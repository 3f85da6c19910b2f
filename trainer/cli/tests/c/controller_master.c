/* A minimal FMI 2.0 co-simulation master in C for a controller FMU, as a C host would drive it:
 * dlopen the extracted FMU's library, instantiate it with the archive's GUID and resources,
 * initialise, run STEPS steps with changing inputs, terminate, free, dlclose.
 *
 * usage: controller_master UNZIPPED_DIR GUID INPUTS OUTPUTS SAMPLE_PERIOD STEPS
 * Inputs have value references 0 .. INPUTS-1, outputs INPUTS .. INPUTS+OUTPUTS-1. Input i at step
 * k is ((7k + 3i) % 11 - 5) / 4 (exact in binary). Prints every logged message as
 * "log <status> <category>: <message>" and, after the last step, "outputs" followed by the bits
 * of each output as 16 hex digits. Exit status: 0 done, 2 fmi2Instantiate refused, 1 otherwise. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *Component;
typedef int Status; /* fmi2OK = 0 */
typedef void (*Logger)(void *, const char *, Status, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *(*allocate)(size_t, size_t);
    void (*free)(void *);
    void (*step_finished)(void *, Status);
    void *environment;
} Callbacks;

static void logger(void *env, const char *name, Status status, const char *category, const char *format, ...) {
    (void)env;
    (void)name;
    va_list args;
    va_start(args, format);
    printf("log %d %s: ", status, category);
    vprintf(format, args);
    printf("\n");
    va_end(args);
}

/* The FMI 2.0 functions this master calls, as pointer types. */
typedef Component (*Instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
typedef Status (*SetupExperiment)(Component, int, double, double, int, double);
typedef Status (*Call)(Component);
typedef Status (*Reals)(Component, const unsigned *, size_t, double *);
typedef Status (*DoStep)(Component, double, double, int);
typedef void (*Free)(Component);

/* Looks a function up, or says which one is missing. */
static void *find(void *lib, const char *name, int *missing) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "%s is not exported\n", name);
        *missing = 1;
    }
    return f;
}

static int run(void *lib, const char *dir, const char *guid, int inputs, int outputs, double h, int steps) {
    int missing = 0;
    Instantiate fmi2Instantiate = (Instantiate)find(lib, "fmi2Instantiate", &missing);
    SetupExperiment fmi2SetupExperiment = (SetupExperiment)find(lib, "fmi2SetupExperiment", &missing);
    Call fmi2EnterInitializationMode = (Call)find(lib, "fmi2EnterInitializationMode", &missing);
    Call fmi2ExitInitializationMode = (Call)find(lib, "fmi2ExitInitializationMode", &missing);
    Reals fmi2SetReal = (Reals)find(lib, "fmi2SetReal", &missing); /* const double * in FMI */
    Reals fmi2GetReal = (Reals)find(lib, "fmi2GetReal", &missing);
    DoStep fmi2DoStep = (DoStep)find(lib, "fmi2DoStep", &missing);
    Call fmi2Terminate = (Call)find(lib, "fmi2Terminate", &missing);
    Free fmi2FreeInstance = (Free)find(lib, "fmi2FreeInstance", &missing);
    if (missing) return 1;

    char uri[4096];
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    Callbacks callbacks = {logger, calloc, free, NULL, NULL};
    Component c = fmi2Instantiate("controller", 1 /* fmi2CoSimulation */, guid, uri, &callbacks, 0, 0);
    if (!c) return 2;
    unsigned *vr = malloc(sizeof(unsigned) * (size_t)(inputs + outputs));
    double *u = malloc(sizeof(double) * (size_t)inputs), *y = malloc(sizeof(double) * (size_t)outputs);
    for (int i = 0; i < inputs + outputs; i++) vr[i] = (unsigned)i;
    int failed = fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) || fmi2EnterInitializationMode(c) ||
                 fmi2ExitInitializationMode(c);
    for (int k = 0; k < steps && !failed; k++) {
        for (int i = 0; i < inputs; i++) u[i] = (double)((7 * k + 3 * i) % 11 - 5) / 4.0;
        failed = fmi2SetReal(c, vr, (size_t)inputs, u) || fmi2DoStep(c, k * h, h, 1) ||
                 fmi2GetReal(c, vr + inputs, (size_t)outputs, y);
    }
    if (!failed) {
        printf("outputs");
        for (int j = 0; j < outputs; j++) {
            uint64_t bits;
            memcpy(&bits, &y[j], sizeof bits);
            printf(" %016llx", (unsigned long long)bits);
        }
        printf("\n");
        failed = fmi2Terminate(c);
    }
    fmi2FreeInstance(c);
    free(vr);
    free(u);
    free(y);
    return failed ? 1 : 0;
}

int main(int argc, char **argv) {
    if (argc != 7) {
        fprintf(stderr, "usage: %s UNZIPPED_DIR GUID INPUTS OUTPUTS SAMPLE_PERIOD STEPS\n", argv[0]);
        return 1;
    }
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/policy_controller.so", argv[1]);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    int status = run(lib, argv[1], argv[2], atoi(argv[3]), atoi(argv[4]), atof(argv[5]), atoi(argv[6]));
    dlclose(lib);
    return status;
}
