/*
 * One Jacobi communication step in C: the same gathers and FMI calls, in the same order,
 * as Master._run_jacobi's Python loop (orchestrator/native.py builds the plan and says
 * when it applies). It saves the Python loop's per-call dispatch: some 18 ctypes calls
 * and their loop per step of the cooperative experiments.
 *
 * No Python API is used by the step: the module is loaded with ctypes (PyDLL when every
 * FMU of the plan wants the GIL held, as the Python loop calls them, else CDLL). The
 * module init below only makes the file importable, so that its path can be found.
 *
 * Compiled with -ffp-contract=off: a gather's linear transformation is factor * value,
 * then + offset, two roundings, as numpy does them (no fused multiply-add).
 */
#include <Python.h>
#include <stddef.h>
#include <stdint.h>

typedef int (*transfer_fn)(void *component, const unsigned int *vr, size_t n, void *values);
typedef int (*step_fn)(void *component, double t, double h, int no_set_prior);

/* dst[k] = src[index[k]] (Real: then * factor[k] + offset[k] when factor is not NULL). */
typedef struct {
    int kind; /* 0: double, 1: int32 (Integer, Boolean) */
    const void *src;
    const intptr_t *index;
    size_t n;
    void *dst;
    const double *factor;
    const double *offset;
} coop_gather;

typedef struct {
    void *function;
    void *component;
    const unsigned int *vr;
    size_t n;
    void *values;
} coop_transfer;

typedef struct {
    void *function;
    void *component;
} coop_stepper;

typedef struct {
    const coop_gather *gathers;
    size_t n_gathers;
    const coop_transfer *setters;
    size_t n_setters;
    const coop_stepper *steppers;
    size_t n_steppers;
    const coop_transfer *getters;
    size_t n_getters;
} coop_plan;

/* The layout of the structures above: orchestrator/native.py declares the same, and uses
 * the module only when this says the version it was written for. */
int coop_jacobi_layout(void)
{
    return 1;
}

/* Phases of a failed call, in *failed = phase * 1000000 + index. */
enum { SET_PHASE = 1, STEP_PHASE = 2, GET_PHASE = 3 };

static void gather(const coop_gather *g)
{
    size_t k;
    if (g->kind == 1) {
        const int32_t *src = (const int32_t *)g->src;
        int32_t *dst = (int32_t *)g->dst;
        for (k = 0; k < g->n; k++)
            dst[k] = src[g->index[k]];
        return;
    }
    const double *src = (const double *)g->src;
    double *dst = (double *)g->dst;
    if (g->factor == NULL) {
        for (k = 0; k < g->n; k++)
            dst[k] = src[g->index[k]];
    } else {
        for (k = 0; k < g->n; k++) {
            double scaled = src[g->index[k]] * g->factor[k];
            dst[k] = scaled + g->offset[k];
        }
    }
}

/*
 * The step from t by h: gathers, then every setter, every fmi2DoStep (t, h,
 * noSetFMUStatePriorToCurrentPoint = true), every getter. Returns 0, or the first status
 * above fmi2Warning with the call in *failed (no further call is made, as in Python).
 */
int coop_jacobi_step(const coop_plan *plan, double t, double h, long *failed)
{
    size_t i;
    int status;
    for (i = 0; i < plan->n_gathers; i++)
        gather(&plan->gathers[i]);
    for (i = 0; i < plan->n_setters; i++) {
        const coop_transfer *c = &plan->setters[i];
        status = ((transfer_fn)c->function)(c->component, c->vr, c->n, c->values);
        if (status > 1) {
            *failed = SET_PHASE * 1000000L + (long)i;
            return status;
        }
    }
    for (i = 0; i < plan->n_steppers; i++) {
        const coop_stepper *s = &plan->steppers[i];
        status = ((step_fn)s->function)(s->component, t, h, 1);
        if (status > 1) {
            *failed = STEP_PHASE * 1000000L + (long)i;
            return status;
        }
    }
    for (i = 0; i < plan->n_getters; i++) {
        const coop_transfer *c = &plan->getters[i];
        status = ((transfer_fn)c->function)(c->component, c->vr, c->n, c->values);
        if (status > 1) {
            *failed = GET_PHASE * 1000000L + (long)i;
            return status;
        }
    }
    return 0;
}

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_jacobi",
    "The C Jacobi step of orchestrator.native (loaded with ctypes).", -1, NULL,
};

PyMODINIT_FUNC PyInit__jacobi(void)
{
    return PyModule_Create(&module);
}
