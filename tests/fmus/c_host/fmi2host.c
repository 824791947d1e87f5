/*
 * fmi2host: a minimal FMI 2.0 co-simulation master in plain C99, run the way the FMU
 * Compliance Checker (fmuCheck) runs an FMU: load the binary with dlopen, look up every
 * function it calls, instantiate with a logger, initialize, step to the stop time with
 * a fixed communication step, read the outputs after each step, terminate and free.
 *
 *   fmi2host DIR MODEL_IDENTIFIER GUID STOP_TIME STEP [VR ...]
 *
 * DIR is the unzipped FMU (binaries/linux64/<MODEL_IDENTIFIER>.so, resources/). The
 * experiment starts at t = 0. The communication points are t_k = k * STEP from an integer
 * counter (no accumulated rounding), the last step is shortened to end on STOP_TIME, and
 * the loop stops when t_k is within 1e-9 (relative) of STOP_TIME: the grid of fmpy's
 * simulate_fmu, so both give the same doStep arguments. No input is set: every variable
 * keeps its start value.
 *
 * stdout: a CSV, header "time,vr<VR>,...", then one row at t = 0 after initialization and
 * one after each step, every value as %.17g (round-trips a double exactly).
 * stderr: the FMU's log messages, and a message naming the call that failed.
 * Exit status: 0 done; 1 a call returned a status other than fmi2OK/fmi2Warning, or the
 * FMU could not be loaded; 2 bad arguments.
 *
 * Compile: gcc -std=c99 -I<fmpy package>/c-code fmi2host.c -o fmi2host -ldl -lm
 * The environment a pythonfmu FMU needs in such a host: fmus/README.md, "A C host".
 */
#define _XOPEN_SOURCE 700 /* realpath, dlopen */

#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* The FMI 2.0 functions this host calls, with the types of fmi2FunctionTypes.h. */
typedef struct {
    void *dll;
    fmi2GetTypesPlatformTYPE *getTypesPlatform;
    fmi2GetVersionTYPE *getVersion;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInitializationMode;
    fmi2ExitInitializationModeTYPE *exitInitializationMode;
    fmi2DoStepTYPE *doStep;
    fmi2GetRealTYPE *getReal;
    fmi2TerminateTYPE *terminate;
} Fmu;

static const char *status_name(fmi2Status status)
{
    switch (status) {
    case fmi2OK: return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error: return "fmi2Error";
    case fmi2Fatal: return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    default: return "unknown status";
    }
}

/*
 * The logger prints the message as it is, not as a printf format: FMI 2.0 calls it a
 * format string, but pythonfmu passes the Python message with no arguments and without
 * escaping '%', so formatting it could read arguments that are not there.
 */
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s] %s %s: %s\n", status_name(status), instance ? instance : "?",
            category ? category : "", message ? message : "");
}

/* The symbol fmi2<name> of the FMU library, or exit with dlerror's message. */
static void *lookup(void *dll, const char *name)
{
    void *symbol;
    dlerror();
    symbol = dlsym(dll, name);
    if (symbol == NULL) {
        const char *error = dlerror();
        fprintf(stderr, "fmi2host: no function %s in the FMU: %s\n", name,
                error ? error : "null symbol");
        exit(1);
    }
    return symbol;
}

static void load(Fmu *fmu, const char *dir, const char *model)
{
    char path[PATH_MAX];
    int n = snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, model);
    if (n < 0 || (size_t)n >= sizeof path) {
        fprintf(stderr, "fmi2host: path too long: %s\n", dir);
        exit(2);
    }
    /* RTLD_NOW: an unresolved symbol (no libpython in the process) fails here, with the
       symbol's name, not at a later call. RTLD_LOCAL: as fmuCheck loads FMUs. */
    fmu->dll = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (fmu->dll == NULL) {
        fprintf(stderr, "fmi2host: cannot load %s: %s\n", path, dlerror());
        exit(1);
    }
    /* ISO C has no cast between object and function pointers; POSIX guarantees that
       dlsym's result converts, and memcpy says so without a warning. */
#define LOOKUP(field, name) do { \
        void *symbol_ = lookup(fmu->dll, name); \
        memcpy(&fmu->field, &symbol_, sizeof fmu->field); \
    } while (0)
    LOOKUP(getTypesPlatform, "fmi2GetTypesPlatform");
    LOOKUP(getVersion, "fmi2GetVersion");
    LOOKUP(instantiate, "fmi2Instantiate");
    LOOKUP(freeInstance, "fmi2FreeInstance");
    LOOKUP(setupExperiment, "fmi2SetupExperiment");
    LOOKUP(enterInitializationMode, "fmi2EnterInitializationMode");
    LOOKUP(exitInitializationMode, "fmi2ExitInitializationMode");
    LOOKUP(doStep, "fmi2DoStep");
    LOOKUP(getReal, "fmi2GetReal");
    LOOKUP(terminate, "fmi2Terminate");
#undef LOOKUP
}

/*
 * "file://" + the absolute path of DIR/resources, every byte other than an RFC 3986
 * unreserved character or '/' percent-encoded, as fmuCheck builds it. (pythonfmu decodes
 * only %20: a folder whose path needs another escape would not be found by it.)
 */
static char *resource_uri(const char *dir)
{
    static const char hex[] = "0123456789ABCDEF";
    char absolute[PATH_MAX];
    char *uri, *out;
    const char *in;
    size_t length;

    if (realpath(dir, absolute) == NULL) {
        fprintf(stderr, "fmi2host: no folder %s: %s\n", dir, strerror(errno));
        exit(2);
    }
    length = strlen(absolute);
    uri = malloc(strlen("file://") + 3 * (length + strlen("/resources")) + 1);
    if (uri == NULL) {
        fprintf(stderr, "fmi2host: out of memory\n");
        exit(1);
    }
    strcpy(uri, "file://");
    out = uri + strlen(uri);
    strncat(absolute, "/resources", sizeof absolute - length - 1);
    for (in = absolute; *in != '\0'; in++) {
        unsigned char c = (unsigned char)*in;
        if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9')
            || c == '-' || c == '.' || c == '_' || c == '~' || c == '/') {
            *out++ = (char)c;
        } else {
            *out++ = '%';
            *out++ = hex[c >> 4];
            *out++ = hex[c & 15];
        }
    }
    *out = '\0';
    return uri;
}

static double parse_real(const char *text, const char *what)
{
    char *end;
    double value;
    errno = 0;
    value = strtod(text, &end);
    if (errno != 0 || end == text || *end != '\0' || !isfinite(value)) {
        fprintf(stderr, "fmi2host: %s is no finite number: %s\n", what, text);
        exit(2);
    }
    return value;
}

static fmi2ValueReference parse_vr(const char *text)
{
    char *end;
    unsigned long value;
    errno = 0;
    value = strtoul(text, &end, 10);
    if (errno != 0 || end == text || *end != '\0' || text[0] == '-' || value > 0xFFFFFFFFUL) {
        fprintf(stderr, "fmi2host: no value reference: %s\n", text);
        exit(2);
    }
    return (fmi2ValueReference)value;
}

/* math.isclose(a, b) with its default rel_tol=1e-9, abs_tol=0, as fmpy tests times. */
static int is_close(double a, double b)
{
    return fabs(a - b) <= 1e-9 * fmax(fabs(a), fabs(b));
}

/*
 * Stop on a status other than fmi2OK or fmi2Warning. After fmi2Fatal FMI 2.0 allows no
 * further call, so the instance is left as it is; after fmi2Discard or fmi2Error it is
 * freed. The library stays loaded: the process ends right after.
 */
static void check(fmi2Status status, const char *call, Fmu *fmu, fmi2Component c)
{
    if (status == fmi2OK || status == fmi2Warning) {
        return;
    }
    fprintf(stderr, "fmi2host: %s returned %s\n", call, status_name(status));
    if (status != fmi2Fatal && c != NULL) {
        fmu->freeInstance(c);
    }
    exit(1);
}

static void print_row(double time, const fmi2Real *values, size_t n)
{
    size_t i;
    printf("%.17g", time);
    for (i = 0; i < n; i++) {
        printf(",%.17g", values[i]);
    }
    putchar('\n');
}

int main(int argc, char **argv)
{
    Fmu fmu;
    fmi2CallbackFunctions callbacks;
    fmi2Component c;
    fmi2ValueReference *vrs;
    fmi2Real *values;
    const char *dir, *model, *guid;
    char *uri;
    double stop, step, time;
    size_t n, i;
    unsigned long k;

    if (argc < 6) {
        fprintf(stderr, "usage: fmi2host DIR MODEL_IDENTIFIER GUID STOP_TIME STEP [VR ...]\n");
        return 2;
    }
    dir = argv[1];
    model = argv[2];
    guid = argv[3];
    stop = parse_real(argv[4], "STOP_TIME");
    step = parse_real(argv[5], "STEP");
    if (step <= 0.0 || stop < 0.0) {
        fprintf(stderr, "fmi2host: STEP must be > 0 and STOP_TIME >= 0\n");
        return 2;
    }
    n = (size_t)(argc - 6);
    vrs = malloc((n ? n : 1) * sizeof *vrs);
    values = malloc((n ? n : 1) * sizeof *values);
    if (vrs == NULL || values == NULL) {
        fprintf(stderr, "fmi2host: out of memory\n");
        return 1;
    }
    for (i = 0; i < n; i++) {
        vrs[i] = parse_vr(argv[6 + i]);
    }

    load(&fmu, dir, model);
    /* As fmuCheck does first: the binary must be an FMI 2.0 one with the default types. */
    if (strcmp(fmu.getVersion(), fmi2Version) != 0
        || strcmp(fmu.getTypesPlatform(), fmi2TypesPlatform) != 0) {
        fprintf(stderr, "fmi2host: the FMU reports FMI version \"%s\", types platform \"%s\"\n",
                fmu.getVersion(), fmu.getTypesPlatform());
        return 1;
    }
    uri = resource_uri(dir);

    memset(&callbacks, 0, sizeof callbacks);
    callbacks.logger = logger;
    callbacks.allocateMemory = calloc;
    callbacks.freeMemory = free;
    callbacks.stepFinished = NULL;
    callbacks.componentEnvironment = NULL;

    c = fmu.instantiate(model, fmi2CoSimulation, guid, uri, &callbacks,
                        fmi2False /* visible */, fmi2True /* loggingOn */);
    if (c == NULL) {
        fprintf(stderr, "fmi2host: fmi2Instantiate returned NULL\n");
        return 1;
    }
    check(fmu.setupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, stop),
          "fmi2SetupExperiment", &fmu, c);
    check(fmu.enterInitializationMode(c), "fmi2EnterInitializationMode", &fmu, c);
    check(fmu.exitInitializationMode(c), "fmi2ExitInitializationMode", &fmu, c);

    printf("time");
    for (i = 0; i < n; i++) {
        printf(",vr%lu", (unsigned long)vrs[i]);
    }
    putchar('\n');
    if (n > 0) {
        check(fmu.getReal(c, vrs, n, values), "fmi2GetReal", &fmu, c);
    }
    print_row(0.0, values, n);

    time = 0.0;
    for (k = 1; !(time > stop || is_close(time, stop)); k++) {
        double next = (double)k * step;
        if (next > stop && !is_close(next, stop)) {
            next = stop;
        }
        check(fmu.doStep(c, time, next - time, fmi2True), "fmi2DoStep", &fmu, c);
        time = next;
        if (n > 0) {
            check(fmu.getReal(c, vrs, n, values), "fmi2GetReal", &fmu, c);
        }
        print_row(time, values, n);
    }
    if (fflush(stdout) != 0) {
        fprintf(stderr, "fmi2host: cannot write the output: %s\n", strerror(errno));
        return 1;
    }

    check(fmu.terminate(c), "fmi2Terminate", &fmu, c);
    fmu.freeInstance(c);
    if (dlclose(fmu.dll) != 0) {
        fprintf(stderr, "fmi2host: dlclose: %s\n", dlerror());
        return 1;
    }
    free(uri);
    free(vrs);
    free(values);
    fprintf(stderr, "fmi2host: done\n");
    return 0;
}
