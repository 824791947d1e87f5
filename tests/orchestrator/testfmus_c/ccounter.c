/* CCounter: a small FMI 2.0 co-simulation FMU written in C, for the orchestrator's tests.
 *
 * The project's own FMUs are Python (pythonfmu), which can neither return fmi2Error nor
 * log from C; third-party FMUs do both. This one has variables of all four types and
 *
 *   y     = k u                      (Real output, direct feedthrough on u)
 *   x    += u h per step (x(0) = 0)  (Real output, a state; held while hold is true)
 *   count = n0 + steps done          (Integer output)
 *   b_out = b_in                     (Boolean output, direct feedthrough on b_in)
 *
 * It returns fmi2Error (with a logged message) from fmi2SetReal for a u that is NaN or
 * above u_max, from
 * fmi2DoStep for a step starting at or after fail_time, and fmi2Warning (logged) for a
 * negative u. A step that does not start where the last one ended (t + h) is flagged
 * like a call out of state (FMI 2.0, 4.2.2). A step starting at or after crash_time logs an fmi2Error and aborts the
 * process, as a crash in native code would. It records every call it gets and flags any call the FMI 2.0 co-simulation
 * state machine does not allow in the state it is in; at fmi2FreeInstance it appends that
 * record (one call per line) to the file named by the String parameter trace, if any.
 * With log_thread true each step logs from a thread of its own and waits for it, as
 * FMUs with solver threads do (FMI 2.0 does not forbid it). With hang_terminate true
 * fmi2Terminate never returns.
 */

#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"

enum { R_K, R_FAIL_TIME, R_U, R_Y, R_X, R_U_MAX, R_CRASH_TIME, N_REAL };
enum { I_N0, I_COUNT, N_INTEGER };
enum { B_HOLD, B_IN, B_OUT, B_LOG_THREAD, B_HANG_TERMINATE, N_BOOLEAN };
enum { S_TRACE, N_STRING };

typedef enum { INSTANTIATED, INITIALIZATION, STEP_COMPLETE, TERMINATED, ERROR } State;

typedef struct {
    fmi2Real r[N_REAL];
    fmi2Integer i[N_INTEGER];
    fmi2Boolean b[N_BOOLEAN];
    char trace[1024];
    char *record;
    size_t record_len;
    State state;
    fmi2CallbackFunctions cb;
    char name[256];
    int logging;
    fmi2Real time; /* where the next step must start: the start, then t + h */
} Instance;

static void note(Instance *c, const char *fmt, ...) {
    char line[512];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(line, sizeof line - 1, fmt, ap);
    va_end(ap);
    if (n < 0) return;
    if (n > (int)sizeof line - 2) n = (int)sizeof line - 2;
    line[n++] = '\n';
    char *grown = realloc(c->record, c->record_len + (size_t)n + 1);
    if (!grown) return;
    c->record = grown;
    memcpy(c->record + c->record_len, line, (size_t)n);
    c->record_len += (size_t)n;
    c->record[c->record_len] = '\0';
}

static void logf_(Instance *c, fmi2Status status, const char *category, const char *msg) {
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, status, category,
                                   "%s", msg);
}

/* Record the call; flag it when the state machine does not allow it in this state. */
static int allowed(Instance *c, const char *fn, unsigned states) {
    note(c, "%s", fn);
    if (!(states & (1u << c->state))) {
        note(c, "ILLEGAL %s in state %d", fn, (int)c->state);
        return 0;
    }
    return 1;
}

#define S(x) (1u << (x))
#define ANY_LIVE (S(INSTANTIATED) | S(INITIALIZATION) | S(STEP_COMPLETE) | S(TERMINATED))
#define ANY (ANY_LIVE | S(ERROR))

static void compute(Instance *c) {
    c->r[R_Y] = c->r[R_K] * c->r[R_U];
    c->b[B_OUT] = c->b[B_IN];
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c_, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    Instance *c = c_;
    (void)n; (void)cats;
    if (!allowed(c, "fmi2SetDebugLogging", ANY)) return fmi2Error;
    c->logging = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0 || !cb) return NULL;
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->cb = *cb;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "?");
    c->logging = logging;
    c->r[R_K] = 2.0;
    c->r[R_FAIL_TIME] = 1e300;
    c->r[R_U_MAX] = 1e300;
    c->r[R_CRASH_TIME] = 1e300;
    c->state = INSTANTIATED;
    note(c, "fmi2Instantiate");
    compute(c);
    return c;
}

void fmi2FreeInstance(fmi2Component c_) {
    Instance *c = c_;
    if (!c) return;
    note(c, "fmi2FreeInstance");
    if (c->trace[0]) {
        FILE *f = fopen(c->trace, "a");
        if (f) {
            fputs(c->record ? c->record : "", f);
            fclose(f);
        }
    }
    free(c->record);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c_, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    Instance *c = c_;
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    if (!allowed(c, "fmi2SetupExperiment", S(INSTANTIATED))) return fmi2Error;
    note(c, "start %.17g", start);
    c->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c_) {
    Instance *c = c_;
    if (!allowed(c, "fmi2EnterInitializationMode", S(INSTANTIATED))) return fmi2Error;
    c->state = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c_) {
    Instance *c = c_;
    if (!allowed(c, "fmi2ExitInitializationMode", S(INITIALIZATION))) return fmi2Error;
    c->i[I_COUNT] = c->i[I_N0];
    c->r[R_X] = 0.0;
    compute(c);
    c->state = STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c_) {
    Instance *c = c_;
    if (!allowed(c, "fmi2Terminate", S(STEP_COMPLETE))) return fmi2Error;
    while (c->b[B_HANG_TERMINATE]) pause(); /* an FMU that never returns */
    c->state = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c_) {
    Instance *c = c_;
    if (!allowed(c, "fmi2Reset", ANY)) return fmi2Error;
    c->state = INSTANTIATED;
    return fmi2OK;
}

#define GET_STATES (S(INITIALIZATION) | S(STEP_COMPLETE) | S(TERMINATED) | S(ERROR))
#define SET_STATES (S(INSTANTIATED) | S(INITIALIZATION) | S(STEP_COMPLETE))
#define BEFORE_STEPPING (S(INSTANTIATED) | S(INITIALIZATION))

/* Which states a variable may be set in (FMI 2.0, 4.2.4): inputs while set calls are
 * allowed at all; fixed parameters and outputs with initial="exact" (x, count) only
 * before fmi2ExitInitializationMode; calculated outputs (y, b_out) never. */
static unsigned set_states(char kind, fmi2ValueReference vr) {
    if ((kind == 'r' && vr == R_U) || (kind == 'b' && vr == B_IN)) return SET_STATES;
    if ((kind == 'r' && vr == R_Y) || (kind == 'b' && vr == B_OUT)) return 0;
    return BEFORE_STEPPING;
}

static int settable(Instance *c, const char *fn, char kind, fmi2ValueReference vr) {
    if (set_states(kind, vr) & (1u << c->state)) return 1;
    note(c, "ILLEGAL %s of valueReference %u in state %d", fn, (unsigned)vr, (int)c->state);
    return 0;
}

static int bad_vr(Instance *c, const char *fn, fmi2ValueReference vr, size_t n) {
    if (vr < n) return 0;
    char msg[128];
    snprintf(msg, sizeof msg, "%s: unknown valueReference %u", fn, (unsigned)vr);
    logf_(c, fmi2Error, "logStatusError", msg);
    c->state = ERROR;
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *c = c_;
    if (!allowed(c, "fmi2GetReal", GET_STATES)) return fmi2Error;
    compute(c);
    for (size_t k = 0; k < n; k++) {
        if (bad_vr(c, "fmi2GetReal", vr[k], N_REAL)) return fmi2Error;
        v[k] = c->r[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Instance *c = c_;
    if (!allowed(c, "fmi2GetInteger", GET_STATES)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (bad_vr(c, "fmi2GetInteger", vr[k], N_INTEGER)) return fmi2Error;
        v[k] = c->i[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Instance *c = c_;
    if (!allowed(c, "fmi2GetBoolean", GET_STATES)) return fmi2Error;
    compute(c);
    for (size_t k = 0; k < n; k++) {
        if (bad_vr(c, "fmi2GetBoolean", vr[k], N_BOOLEAN)) return fmi2Error;
        v[k] = c->b[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Instance *c = c_;
    if (!allowed(c, "fmi2GetString", GET_STATES)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (bad_vr(c, "fmi2GetString", vr[k], N_STRING)) return fmi2Error;
        v[k] = c->trace;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Instance *c = c_;
    if (!allowed(c, "fmi2SetReal", SET_STATES)) return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t k = 0; k < n; k++) {
        if (bad_vr(c, "fmi2SetReal", vr[k], N_REAL)) return fmi2Error;
        if (!settable(c, "fmi2SetReal", 'r', vr[k])) return fmi2Error;
        if (vr[k] == R_U && (isnan(v[k]) || v[k] > c->r[R_U_MAX])) {
            char msg[128];
            snprintf(msg, sizeof msg, "CCounter: input u = %g is NaN or above u_max", v[k]);
            logf_(c, fmi2Error, "logStatusError", msg);
            c->state = ERROR;
            return fmi2Error;
        }
        if (vr[k] == R_U && v[k] < 0.0) {
            logf_(c, fmi2Warning, "logStatusWarning", "CCounter: input u is negative");
            status = fmi2Warning;
        }
        c->r[vr[k]] = v[k];
    }
    return status;
}

fmi2Status fmi2SetInteger(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Instance *c = c_;
    if (!allowed(c, "fmi2SetInteger", SET_STATES)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (bad_vr(c, "fmi2SetInteger", vr[k], N_INTEGER)) return fmi2Error;
        if (!settable(c, "fmi2SetInteger", 'i', vr[k])) return fmi2Error;
        c->i[vr[k]] = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Instance *c = c_;
    if (!allowed(c, "fmi2SetBoolean", SET_STATES)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (bad_vr(c, "fmi2SetBoolean", vr[k], N_BOOLEAN)) return fmi2Error;
        if (!settable(c, "fmi2SetBoolean", 'b', vr[k])) return fmi2Error;
        c->b[vr[k]] = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Instance *c = c_;
    if (!allowed(c, "fmi2SetString", SET_STATES)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (bad_vr(c, "fmi2SetString", vr[k], N_STRING)) return fmi2Error;
        if (!settable(c, "fmi2SetString", 's', vr[k])) return fmi2Error;
        snprintf(c->trace, sizeof c->trace, "%s", v[k] ? v[k] : "");
    }
    return fmi2OK;
}

static void *log_in_thread(void *c_) {
    Instance *c = c_;
    logf_(c, fmi2OK, "logAll", "CCounter: logged from a thread of the step");
    return NULL;
}

fmi2Status fmi2DoStep(fmi2Component c_, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *c = c_;
    (void)noSetPrior;
    if (!allowed(c, "fmi2DoStep", S(STEP_COMPLETE))) return fmi2Error;
    note(c, "step %.17g %.17g", t, h);
    /* FMI 2.0, 4.2.2: a step integrates from t to t + h, the next communication point. */
    if (t != c->time)
        note(c, "ILLEGAL fmi2DoStep from t = %.17g: the last step ended at %.17g", t, c->time);
    if (t >= c->r[R_CRASH_TIME]) {
        char msg[128];
        snprintf(msg, sizeof msg, "CCounter: crashing in the step at t = %g (crash_time)", t);
        logf_(c, fmi2Error, "logStatusError", msg);
        abort();
    }
    if (t >= c->r[R_FAIL_TIME]) {
        char msg[128];
        snprintf(msg, sizeof msg, "CCounter: step at t = %g refused (fail_time)", t);
        logf_(c, fmi2Error, "logStatusError", msg);
        c->state = ERROR;
        return fmi2Error;
    }
    if (c->b[B_LOG_THREAD]) {
        pthread_t thread;
        if (pthread_create(&thread, NULL, log_in_thread, c) == 0) pthread_join(thread, NULL);
    }
    if (!c->b[B_HOLD]) c->r[R_X] += c->r[R_U] * h;
    c->i[I_COUNT] += 1;
    c->time = t + h;
    compute(c);
    return fmi2OK;
}

/* Not supported (canGetAndSetFMUstate and the derivatives are false in the
 * modelDescription): a master must not call them. */
#define UNSUPPORTED(call) { Instance *c = c_; allowed(c, call, 0); return fmi2Error; }
fmi2Status fmi2GetFMUstate(fmi2Component c_, fmi2FMUstate *s) { (void)s; UNSUPPORTED("fmi2GetFMUstate") }
fmi2Status fmi2SetFMUstate(fmi2Component c_, fmi2FMUstate s) { (void)s; UNSUPPORTED("fmi2SetFMUstate") }
fmi2Status fmi2FreeFMUstate(fmi2Component c_, fmi2FMUstate *s) { (void)s; UNSUPPORTED("fmi2FreeFMUstate") }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c_, fmi2FMUstate s, size_t *n) { (void)s; (void)n; UNSUPPORTED("fmi2SerializedFMUstateSize") }
fmi2Status fmi2SerializeFMUstate(fmi2Component c_, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; UNSUPPORTED("fmi2SerializeFMUstate") }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c_, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)s; (void)b; (void)n; UNSUPPORTED("fmi2DeSerializeFMUstate") }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c_, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz; UNSUPPORTED("fmi2GetDirectionalDerivative") }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c_, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v; UNSUPPORTED("fmi2SetRealInputDerivatives") }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c_, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) {
    (void)vr; (void)n; (void)o; (void)v; UNSUPPORTED("fmi2GetRealOutputDerivatives") }
fmi2Status fmi2CancelStep(fmi2Component c_) UNSUPPORTED("fmi2CancelStep")
fmi2Status fmi2GetStatus(fmi2Component c_, const fmi2StatusKind k, fmi2Status *v) { (void)k; (void)v; UNSUPPORTED("fmi2GetStatus") }
fmi2Status fmi2GetRealStatus(fmi2Component c_, const fmi2StatusKind k, fmi2Real *v) { (void)k; (void)v; UNSUPPORTED("fmi2GetRealStatus") }
fmi2Status fmi2GetIntegerStatus(fmi2Component c_, const fmi2StatusKind k, fmi2Integer *v) { (void)k; (void)v; UNSUPPORTED("fmi2GetIntegerStatus") }
fmi2Status fmi2GetBooleanStatus(fmi2Component c_, const fmi2StatusKind k, fmi2Boolean *v) { (void)k; (void)v; UNSUPPORTED("fmi2GetBooleanStatus") }
fmi2Status fmi2GetStringStatus(fmi2Component c_, const fmi2StatusKind k, fmi2String *v) { (void)k; (void)v; UNSUPPORTED("fmi2GetStringStatus") }
