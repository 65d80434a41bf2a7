/* The TRMS model's kernels for one run, compiled twins of Python functions, for floats (a
 * batch of runs over vector lanes is _batch.c's):
 *
 * - Rk4: one RK4 step of trms_plant.dynamics' rhs() (trms_plant.model's make_stepper());
 * - OutputDerivatives: the outputs' derivatives that the laws and the observer invert,
 *   trms_plant.dynamics' output_terms() (trms_plant.linearization).
 *
 * The model's terms are not written here: _dynamics.h is generated from trms_plant/dynamics.py
 * (trms_plant.codegen), one C function per variant of the model, every operation in Python's
 * order. The module is built without contraction into fused multiply-adds (-ffp-contract=off)
 * and without fast-math: IEEE 754 double arithmetic then gives the same bits as CPython's float
 * operations, and sin, cos and tanh are the C library's, as math.sin, math.cos and math.tanh
 * are. test_compiled_kernels.py checks the bits against the Python functions for every variant
 * of the model. What is written here is the integrator (RK4), the Python bindings and the
 * constants' fields.
 *
 * Optional: when it is not built (no C compiler), the plant, the laws and the observer run the
 * Python functions.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

typedef struct {
    PyObject_HEAD
    double I1, I2, a1, b1, a2, b2, Mg, B1psi, B1phi, Kgy, H2;
    double K1T, T10T, K2T, T20T, B2psi, B2phi, kr, inv_v, Kc, T0, Tp;
    int full, coulomb1, coulomb2, pitch_free, yaw_free;
    int variant;                    /* RHS_INDEX: which generated rhs */
} Rk4;

typedef struct {
    PyObject_HEAD
    double I1, I2, a1, b1, a2, b2, Mg, B1psi, B1phi, k1, k2, n_r1, n_r2, Kc, T0, Tp, kr;
    double kgy, h2, a1x2, a2x2, n_mg, h2x2, n_kgy, d1_dpsi, d2_dphi, dmr_du1_full, floor;
    int full, coupling, partials;
    int variant;                    /* TERMS_INDEX: which generated output_terms */
} Terms;

#include "_dynamics.h"

/* math.sin's and math.cos's refusal of an infinite argument, as Python raises it */
static PyObject *domain_error(void)
{
    PyErr_SetString(PyExc_ValueError, "math domain error");
    return NULL;
}

/* n floats out of a sequence of n numbers; -1 with an exception set otherwise */
static int floats(PyObject *seq, double *out, Py_ssize_t n, const char *what)
{
    PyObject *fast = PySequence_Fast(seq, what);
    if (fast == NULL)
        return -1;
    if (PySequence_Fast_GET_SIZE(fast) != n) {
        PyErr_Format(PyExc_ValueError, "%s: %zd values expected, got %zd", what, n,
                     PySequence_Fast_GET_SIZE(fast));
        Py_DECREF(fast);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(fast);
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(items[i]);
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fast);
            return -1;
        }
    }
    Py_DECREF(fast);
    return 0;
}

/* The arguments (x, u1, u2, d[, h]) of step() and rhs(); -1 with an exception set */
static int read_args(PyObject *const *args, Py_ssize_t nargs, Py_ssize_t want,
                     const char *usage, double *x, double *u, double *d, double *h)
{
    if (nargs != want) {
        PyErr_Format(PyExc_TypeError, "%s: %zd arguments, got %zd", usage, want, nargs);
        return -1;
    }
    if (floats(args[0], x, 7, "x") < 0 || floats(args[3], d, 4, "d") < 0)
        return -1;
    u[0] = PyFloat_AsDouble(args[1]);
    u[1] = PyFloat_AsDouble(args[2]);
    if (want > 4)
        *h = PyFloat_AsDouble(args[4]);
    return PyErr_Occurred() ? -1 : 0;
}

/* One RK4 step of size h of ``rhs`` from x (7 states, replaced by the result), inputs held;
 * -1 for an infinite angle (math.sin's domain error), x then unspecified */
static int rk4(const Rk4 *k, RhsFn rhs, double *x, double u1, double u2, const double *d,
               double h)
{
    /* the stages' slopes a, b, c, e; each of the first three moves y from x by its step */
    double slope[4][7], y[7], h2 = 0.5 * h, h6 = h / 6.0;
    const double step[3] = {h2, h2, h};
    const double *at = x;
    for (int s = 0; s < 4; s++) {
        if (rhs(k, at, u1, u2, d, slope[s]) < 0)
            return -1;
        for (int i = 0; s < 3 && i < 7; i++)
            y[i] = x[i] + step[s] * slope[s][i];
        at = y;
    }
    for (int i = 0; i < 7; i++)
        x[i] = x[i] + h6 * (slope[0][i] + 2.0 * (slope[1][i] + slope[2][i]) + slope[3][i]);
    return 0;
}

/* a new tuple of the n floats v[0..n-1] (NULL with an exception if one cannot be made) */
static PyObject *tuple_of(const double *v, Py_ssize_t n)
{
    PyObject *t = PyTuple_New(n);
    if (t == NULL)
        return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

/* step(x, u1, u2, d, h) -> the state after one RK4 step of size h, inputs held */
static PyObject *Rk4_step(Rk4 *k, PyObject *const *args, Py_ssize_t nargs)
{
    double x[7], u[2], d[4], h;
    if (read_args(args, nargs, 5, "step(x, u1, u2, d, h)", x, u, d, &h) < 0)
        return NULL;
    if (rk4(k, RHS[k->variant], x, u[0], u[1], d, h) < 0)
        return domain_error();
    return tuple_of(x, 7);
}

/* rhs(x, u1, u2, d) -> dx (for the tests: the right-hand side alone) */
static PyObject *Rk4_rhs(Rk4 *k, PyObject *const *args, Py_ssize_t nargs)
{
    double x[7], u[2], d[4], dx[7];
    if (read_args(args, nargs, 4, "rhs(x, u1, u2, d)", x, u, d, NULL) < 0)
        return NULL;
    if (RHS[k->variant](k, x, u[0], u[1], d, dx) < 0)
        return domain_error();
    return tuple_of(dx, 7);
}

static const char *const KEYWORDS[] = {
    "I1", "I2", "a1", "b1", "a2", "b2", "Mg", "B1psi", "B1phi", "Kgy", "H2", "K1T", "T10T",
    "K2T", "T20T", "B2psi", "B2phi", "kr", "inv_v", "Kc", "T0", "Tp", "full", "coulomb1",
    "coulomb2", "pitch_free", "yaw_free", NULL};

static int Rk4_init(Rk4 *k, PyObject *args, PyObject *kwargs)
{
    int ok = PyArg_ParseTupleAndKeywords(
        args, kwargs, "$ddddddddddddddddddddddppppp", (char **)KEYWORDS,
        &k->I1, &k->I2, &k->a1, &k->b1, &k->a2, &k->b2, &k->Mg, &k->B1psi, &k->B1phi,
        &k->Kgy, &k->H2, &k->K1T, &k->T10T, &k->K2T, &k->T20T, &k->B2psi, &k->B2phi, &k->kr,
        &k->inv_v, &k->Kc, &k->T0, &k->Tp, &k->full, &k->coulomb1, &k->coulomb2,
        &k->pitch_free, &k->yaw_free);
    k->variant = RHS_INDEX(k);
    return ok ? 0 : -1;
}

static PyMethodDef Rk4_methods[] = {
    {"step", (PyCFunction)(void (*)(void))Rk4_step, METH_FASTCALL,
     "step(x, u1, u2, d, h) -> the state after one RK4 step of size h"},
    {"rhs", (PyCFunction)(void (*)(void))Rk4_rhs, METH_FASTCALL,
     "rhs(x, u1, u2, d) -> the state's derivative"},
    {NULL, NULL, 0, NULL}};

/* a type of this module: its constants (a struct), set by keyword in init, and its methods */
#define KERNEL_TYPE(name, cstruct, doc, methods, init) {                                      \
    PyVarObject_HEAD_INIT(NULL, 0)                                                           \
    .tp_name = "trms_plant._kernels." name, .tp_basicsize = sizeof(cstruct),                 \
    .tp_flags = Py_TPFLAGS_DEFAULT, .tp_doc = doc, .tp_methods = methods,                    \
    .tp_init = (initproc)init, .tp_new = PyType_GenericNew}

static PyTypeObject Rk4Type = KERNEL_TYPE(
    "Rk4", Rk4, "The model's constants, bound once (see trms_plant.model.make_stepper).",
    Rk4_methods, Rk4_init);

/* -- the outputs' derivatives (trms_plant.linearization.make_output_derivatives' f) -------- */

/* terms(x) -> (y1'', y2'', F1, F2, g11, g21, g22[, the partials]), f's tuple */
static PyObject *Terms_call(Terms *k, PyObject *const *args, Py_ssize_t nargs)
{
    double x[7];
    if (nargs != 1) {
        PyErr_Format(PyExc_TypeError, "terms(x): 1 argument, got %zd", nargs);
        return NULL;
    }
    if (floats(args[0], x, 7, "x") < 0)
        return NULL;
    double out[12];
    if (TERMS[k->variant](k, x, out) < 0)
        return domain_error();
    return tuple_of(out, k->partials ? 12 : 7);
}

static const char *const TERMS_KEYWORDS[] = {
    "I1", "I2", "a1", "b1", "a2", "b2", "Mg", "B1psi", "B1phi", "k1", "k2", "n_r1", "n_r2",
    "Kc", "T0", "Tp", "kr", "kgy", "h2", "a1x2", "a2x2", "n_mg", "h2x2", "n_kgy", "d1_dpsi",
    "d2_dphi", "dmr_du1_full", "floor", "full", "coupling", "partials", NULL};

static int Terms_init(Terms *k, PyObject *args, PyObject *kwargs)
{
    int ok = PyArg_ParseTupleAndKeywords(
        args, kwargs, "$ddddddddddddddddddddddddddddppp", (char **)TERMS_KEYWORDS,
        &k->I1, &k->I2, &k->a1, &k->b1, &k->a2, &k->b2, &k->Mg, &k->B1psi, &k->B1phi,
        &k->k1, &k->k2, &k->n_r1, &k->n_r2, &k->Kc, &k->T0, &k->Tp, &k->kr, &k->kgy, &k->h2,
        &k->a1x2, &k->a2x2, &k->n_mg, &k->h2x2, &k->n_kgy, &k->d1_dpsi, &k->d2_dphi,
        &k->dmr_du1_full, &k->floor, &k->full, &k->coupling, &k->partials);
    k->variant = TERMS_INDEX(k);
    return ok ? 0 : -1;
}

static PyMethodDef Terms_methods[] = {
    {"terms", (PyCFunction)(void (*)(void))Terms_call, METH_FASTCALL,
     "terms(x) -> (y1'', y2'', F1, F2, g11, g21, g22[, partials])"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject TermsType = KERNEL_TYPE(
    "OutputDerivatives", Terms,
    "The linearization's constants, bound once (trms_plant.linearization).", Terms_methods,
    Terms_init);


static PyMethodDef module_methods[] = {
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_kernels", "The TRMS model's kernels, compiled.", -1,
    module_methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__kernels(void)
{
    if (PyType_Ready(&Rk4Type) < 0 || PyType_Ready(&TermsType) < 0)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    if (PyModule_AddObjectRef(m, "Rk4", (PyObject *)&Rk4Type) < 0 ||
        PyModule_AddObjectRef(m, "OutputDerivatives", (PyObject *)&TermsType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
