/* The TRMS model's kernels for one run, compiled twins of Python functions, for floats (a
 * batch of runs stays in Python, over numpy arrays):
 *
 * - Rk4: one RK4 step, trms_plant.model's make_rhs() and rk4_step();
 * - OutputDerivatives: the outputs' derivatives that the laws and the observer invert,
 *   trms_plant.linearization's make_output_derivatives().
 *
 * Every expression is the Python one, operand for operand and in the same order, and the
 * module is built without contraction into fused multiply-adds (-ffp-contract=off) and
 * without fast-math: IEEE 754 double arithmetic then gives the same bits as CPython's float
 * operations, and sin, cos and tanh are the C library's, as math.sin, math.cos and math.tanh
 * are. test_compiled_kernels.py checks the bits against the Python functions for every
 * variant of the model.
 *
 * Optional: when it is not built (no C compiler), the plant, the laws and the observer run the
 * Python functions.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

typedef struct {
    PyObject_HEAD
    double I1, I2, a1, b1, a2, b2, Mg, B1psi, B1phi, Kgy, H2;
    double K1T, T10T, K2T, T20T, B2psi, B2phi, kr, inv_v, Kc, T0, Tp;
    int full, coulomb1, coulomb2, pitch_free, yaw_free;
} Rk4;

/* make_rhs()'s rhs: dx from x (7 states), the voltages and the disturbances d (4) */
static void rhs(const Rk4 *k, const double *x, double u1, double u2, const double *d,
                double *dx)
{
    double psi = x[0], dpsi = x[1], dphi = x[3], tau1 = x[4], tau2 = x[5], mr = x[6];
    double m1 = k->a1 * tau1 * fabs(tau1) + k->b1 * tau1;
    double m2 = k->a2 * tau2 * fabs(tau2) + k->b2 * tau2;
    double dtau1 = k->K1T * u1 - k->T10T * tau1 + d[1];
    double dtau2 = k->K2T * u2 - k->T20T * tau2 + d[3];
    double ddpsi = 0.0, ddphi = 0.0, dmr = 0.0;
    if (k->pitch_free) {
        double fr1 = k->B1psi * dpsi;
        if (k->coulomb1)
            fr1 += k->B2psi * tanh(dpsi * k->inv_v);
        ddpsi = (m1 - k->Mg * sin(psi) - fr1 - k->Kgy * m1 * dphi * cos(psi)
                 + k->H2 * sin(2.0 * psi) * dphi * dphi) / k->I1 + d[0];
    }
    if (k->full)
        dmr = (k->Kc * (k->T0 * dtau1 + tau1) - mr) / k->Tp;
    else
        mr = k->kr * m1;
    if (k->yaw_free) {
        double fr2 = k->B1phi * dphi;
        if (k->coulomb2)
            fr2 += k->B2phi * tanh(dphi * k->inv_v);
        ddphi = (m2 - fr2 - mr) / k->I2 + d[2];
    }
    dx[0] = dpsi; dx[1] = ddpsi; dx[2] = dphi; dx[3] = ddphi;
    dx[4] = dtau1; dx[5] = dtau2; dx[6] = dmr;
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

/* step(x, u1, u2, d, h) -> the state after one RK4 step of size h, inputs held */
static PyObject *Rk4_step(Rk4 *k, PyObject *const *args, Py_ssize_t nargs)
{
    double x[7], u[2], d[4], h, a[7], b[7], c[7], e[7], y[7];
    if (read_args(args, nargs, 5, "step(x, u1, u2, d, h)", x, u, d, &h) < 0)
        return NULL;
    double u1 = u[0], u2 = u[1], h2 = 0.5 * h;
    rhs(k, x, u1, u2, d, a);
    for (int i = 0; i < 7; i++)
        y[i] = x[i] + h2 * a[i];
    rhs(k, y, u1, u2, d, b);
    for (int i = 0; i < 7; i++)
        y[i] = x[i] + h2 * b[i];
    rhs(k, y, u1, u2, d, c);
    for (int i = 0; i < 7; i++)
        y[i] = x[i] + h * c[i];
    rhs(k, y, u1, u2, d, e);
    double h6 = h / 6.0;
    PyObject *out = PyTuple_New(7);
    if (out == NULL)
        return NULL;
    for (int i = 0; i < 7; i++) {
        PyObject *v = PyFloat_FromDouble(x[i] + h6 * (a[i] + 2.0 * (b[i] + c[i]) + e[i]));
        if (v == NULL) {
            Py_DECREF(out);
            return NULL;
        }
        PyTuple_SET_ITEM(out, i, v);
    }
    return out;
}

/* rhs(x, u1, u2, d) -> dx (for the tests: the right-hand side alone) */
static PyObject *Rk4_rhs(Rk4 *k, PyObject *const *args, Py_ssize_t nargs)
{
    double x[7], u[2], d[4], dx[7];
    if (read_args(args, nargs, 4, "rhs(x, u1, u2, d)", x, u, d, NULL) < 0)
        return NULL;
    rhs(k, x, u[0], u[1], d, dx);
    return Py_BuildValue("(ddddddd)", dx[0], dx[1], dx[2], dx[3], dx[4], dx[5], dx[6]);
}

static const char *const KEYWORDS[] = {
    "I1", "I2", "a1", "b1", "a2", "b2", "Mg", "B1psi", "B1phi", "Kgy", "H2", "K1T", "T10T",
    "K2T", "T20T", "B2psi", "B2phi", "kr", "inv_v", "Kc", "T0", "Tp", "full", "coulomb1",
    "coulomb2", "pitch_free", "yaw_free", NULL};

static int Rk4_init(Rk4 *k, PyObject *args, PyObject *kwargs)
{
    return PyArg_ParseTupleAndKeywords(
        args, kwargs, "$ddddddddddddddddddddddppppp", (char **)KEYWORDS,
        &k->I1, &k->I2, &k->a1, &k->b1, &k->a2, &k->b2, &k->Mg, &k->B1psi, &k->B1phi,
        &k->Kgy, &k->H2, &k->K1T, &k->T10T, &k->K2T, &k->T20T, &k->B2psi, &k->B2phi, &k->kr,
        &k->inv_v, &k->Kc, &k->T0, &k->Tp, &k->full, &k->coulomb1, &k->coulomb2,
        &k->pitch_free, &k->yaw_free) ? 0 : -1;
}

static PyMethodDef Rk4_methods[] = {
    {"step", (PyCFunction)(void (*)(void))Rk4_step, METH_FASTCALL,
     "step(x, u1, u2, d, h) -> the state after one RK4 step of size h"},
    {"rhs", (PyCFunction)(void (*)(void))Rk4_rhs, METH_FASTCALL,
     "rhs(x, u1, u2, d) -> the state's derivative"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject Rk4Type = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "trms_plant._kernels.Rk4",
    .tp_basicsize = sizeof(Rk4),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "The model's constants, bound once (see trms_plant.model.make_stepper).",
    .tp_methods = Rk4_methods,
    .tp_init = (initproc)Rk4_init,
    .tp_new = PyType_GenericNew,
};

/* -- the outputs' derivatives (trms_plant.linearization.make_output_derivatives' f) -------- */

typedef struct {
    PyObject_HEAD
    double I1, I2, a1, b1, a2, b2, Mg, B1psi, B1phi, k1, k2, n_r1, n_r2, Kc, T0, Tp, kr;
    double kgy, h2, a1x2, a2x2, n_mg, h2x2, n_kgy, d1_dpsi, d2_dphi, dmr_du1_full, floor;
    int full, coupling, partials;
} Terms;

/* math.sin's and math.cos's refusal of an infinite argument (a NaN passes through) */
static int domain(double v)
{
    if (isinf(v)) {
        PyErr_SetString(PyExc_ValueError, "math domain error");
        return -1;
    }
    return 0;
}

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
    double psi = x[0], dpsi = x[1], dphi = x[3], tau1 = x[4], tau2 = x[5], mr = x[6];
    double at1 = fabs(tau1), at2 = fabs(tau2);
    double m1 = k->a1 * tau1 * at1 + k->b1 * tau1;
    double m2 = k->a2 * tau2 * at2 + k->b2 * tau2;
    double dm1 = k->a1x2 * at1 + k->b1;
    double dm2 = k->a2x2 * at2 + k->b2;
    double dtau1_0 = k->n_r1 * tau1;
    double dtau2_0 = k->n_r2 * tau2;
    if (domain(psi) < 0)
        return NULL;
    double s = sin(psi), c = cos(psi);
    double mr_eff, dmr_0, dmr_du1;
    if (!k->coupling) {
        mr_eff = dmr_0 = dmr_du1 = 0.0;
    } else if (k->full) {
        mr_eff = mr;
        dmr_0 = (k->Kc * (k->T0 * dtau1_0 + tau1) - mr) / k->Tp;
        dmr_du1 = k->dmr_du1_full;
    } else {
        mr_eff = k->kr * m1;
        dmr_0 = k->kr * dm1 * dtau1_0;
        dmr_du1 = k->kr * dm1 * k->k1;
    }
    if (domain(2.0 * psi) < 0)
        return NULL;
    double s2 = sin(2.0 * psi), c2 = cos(2.0 * psi);
    double dphi2 = dphi * dphi;
    double y1dd = (m1 - k->Mg * s - k->B1psi * dpsi - k->kgy * m1 * dphi * c
                   + k->h2 * s2 * dphi2) / k->I1;
    double y2dd = (m2 - k->B1phi * dphi - mr_eff) / k->I2;
    double d1_psi = (k->n_mg * c + k->kgy * m1 * dphi * s + k->h2x2 * c2 * dphi2) / k->I1;
    double d1_dphi = (k->n_kgy * m1 * c + k->h2x2 * s2 * dphi) / k->I1;
    double gyro = 1.0 - k->kgy * dphi * c;
    if (gyro < k->floor)
        gyro = k->floor;
    double d1_tau1 = dm1 * gyro / k->I1;
    double d2_tau2 = dm2 / k->I2;
    double F1 = d1_psi * dpsi + k->d1_dpsi * y1dd + d1_dphi * y2dd + d1_tau1 * dtau1_0;
    double F2 = k->d2_dphi * y2dd + d2_tau2 * dtau2_0 - dmr_0 / k->I2;
    double out[12] = {y1dd, y2dd, F1, F2, d1_tau1 * k->k1, -dmr_du1 / k->I2, d2_tau2 * k->k2,
                      d1_psi, k->d1_dpsi, d1_tau1, k->d2_dphi, d2_tau2};
    Py_ssize_t n = k->partials ? 12 : 7;
    PyObject *t = PyTuple_New(n);
    if (t == NULL)
        return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *v = PyFloat_FromDouble(out[i]);
        if (v == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, v);
    }
    return t;
}

static const char *const TERMS_KEYWORDS[] = {
    "I1", "I2", "a1", "b1", "a2", "b2", "Mg", "B1psi", "B1phi", "k1", "k2", "n_r1", "n_r2",
    "Kc", "T0", "Tp", "kr", "kgy", "h2", "a1x2", "a2x2", "n_mg", "h2x2", "n_kgy", "d1_dpsi",
    "d2_dphi", "dmr_du1_full", "floor", "full", "coupling", "partials", NULL};

static int Terms_init(Terms *k, PyObject *args, PyObject *kwargs)
{
    return PyArg_ParseTupleAndKeywords(
        args, kwargs, "$ddddddddddddddddddddddddddddppp", (char **)TERMS_KEYWORDS,
        &k->I1, &k->I2, &k->a1, &k->b1, &k->a2, &k->b2, &k->Mg, &k->B1psi, &k->B1phi,
        &k->k1, &k->k2, &k->n_r1, &k->n_r2, &k->Kc, &k->T0, &k->Tp, &k->kr, &k->kgy, &k->h2,
        &k->a1x2, &k->a2x2, &k->n_mg, &k->h2x2, &k->n_kgy, &k->d1_dpsi, &k->d2_dphi,
        &k->dmr_du1_full, &k->floor, &k->full, &k->coupling, &k->partials) ? 0 : -1;
}

static PyMethodDef Terms_methods[] = {
    {"terms", (PyCFunction)(void (*)(void))Terms_call, METH_FASTCALL,
     "terms(x) -> (y1'', y2'', F1, F2, g11, g21, g22[, partials])"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject TermsType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "trms_plant._kernels.OutputDerivatives",
    .tp_basicsize = sizeof(Terms),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "The linearization's constants, bound once (trms_plant.linearization).",
    .tp_methods = Terms_methods,
    .tp_init = (initproc)Terms_init,
    .tp_new = PyType_GenericNew,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_kernels", "The TRMS model's kernels for one run, compiled.", -1,
    NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__kernels(void)
{
    if (PyType_Ready(&Rk4Type) < 0 || PyType_Ready(&TermsType) < 0)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    Py_INCREF(&Rk4Type);
    if (PyModule_AddObject(m, "Rk4", (PyObject *)&Rk4Type) < 0) {
        Py_DECREF(&Rk4Type);
        Py_DECREF(m);
        return NULL;
    }
    Py_INCREF(&TermsType);
    if (PyModule_AddObject(m, "OutputDerivatives", (PyObject *)&TermsType) < 0) {
        Py_DECREF(&TermsType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
