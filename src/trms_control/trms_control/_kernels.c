/* The sliding-mode controller's period for one run, compiled: the twin of
 * trms_control.laws.Controller.update() for floats (a batch of runs stays in Python).
 *
 * A SlidingModeLaw is built for a controller's two axes (surface and reaching law, their gains
 * read once) and its model terms (the callable the Python path calls). Its update(controller,
 * dt, x, ref) does what Controller.update does, in the same order: the error coordinates, each
 * axis's surface, drift and reaching term, the model inversion, the clamp, the integrals with
 * their anti-windup, the bumpless offset's decay. The laws' state stays where the Python path
 * keeps it, in the Python objects (the axes' z, s, drift and r, the super-twisting w, the
 * controller's u, u_eq, u_sw and offset), read and written here: a switch, a reset or a look
 * at the state between two periods sees what the Python path would have left.
 *
 * Every expression is the Python one, operand for operand and in the same order; built without
 * fused multiply-adds or fast-math, with the C library's exp, pow and sqrt as math's and
 * float's are: the same bits. What Python raises, this raises: a division by a zero model gain
 * (ZeroDivisionError), a power out of range (OverflowError), whatever the model terms raise.
 * test_compiled_law.py holds it to the Python law for every law and variant.
 *
 * Optional: when it is not built (no C compiler), the controller runs the Python law.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>

enum { LINEAR, INTEGRAL, TERMINAL };
enum { SIGN, SMOOTH, SUPER_TWISTING };

typedef struct {
    PyObject *axis, *reaching;      /* the Python objects whose state this reads and writes */
    int surface, law, uses_integral, continuous;
    double c1, c2, ki;              /* the linear part (an integral surface's a1, a2) and z's */
    double beta, gamma, eps, ta, tb;    /* terminal: sig^gamma and its cubic core a e + b e^3 */
    double k, zeta, boundary;       /* sign: k; smooth: eta (as k), zeta, the boundary layer */
    double alpha, w_beta;           /* super-twisting */
} Axis;

typedef struct {
    PyObject_HEAD
    PyObject *terms;                /* the model terms' callable, f(x) -> (y1'', ..., g22) */
    Axis axes[2];
    double u_max, tau;
} Law;

static PyObject *S_Z, *S_S, *S_DRIFT, *S_R, *S_W, *S_U, *S_UEQ, *S_USW, *S_OFFSET;
/* Raised for a gain that is not a float (axes built by hand, a batch's arrays): the caller
 * runs the Python law for such axes. A TypeError, so that it reads as one elsewhere. */
static PyObject *GainNotFloat;

#include "_pyfloat.h"

/* -- one axis: SlidingAxis.v and .advance ------------------------------------------------- */

/* the wanted e''' from the error coordinates; sets the axis's s, drift and r */
static int axis_v(const Axis *a, double e, double e1, double e2, double *v, double *drift_out,
                  double *r_out, double *s_out)
{
    double z, s, drift;
    if (get_float(a->axis, S_Z, &z) < 0)
        return -1;
    s = e2 + a->c2 * e1 + a->c1 * e;
    drift = a->c2 * e2 + a->c1 * e1;
    if (a->surface == TERMINAL) {
        /* TerminalSurface.terminal: both branches evaluated, as select() gets both */
        double ae = fabs(e), g = a->gamma, p_g, p_g1, e3;
        int outer = ae >= a->eps;
        ae = outer ? ae : a->eps;
        if (power(ae, g, &p_g) < 0 || power(e, 3.0, &e3) < 0 || power(ae, g - 1.0, &p_g1) < 0)
            return -1;
        double sg = outer ? sgn(e) * p_g : a->ta * e + a->tb * e3;
        double dsg = outer ? g * p_g1 : a->ta + 3.0 * a->tb * e * e;
        s = s + a->beta * sg;
        drift = drift + a->beta * dsg * e1;
    }
    if (a->uses_integral) {
        s = s + a->ki * z;
        drift = drift + a->ki * e;
    }
    double r;
    if (a->law == SIGN) {
        r = -a->k * sgn(s);
    } else if (a->law == SMOOTH) {
        double sat;
        if (a->boundary <= 0.0) {
            sat = sgn(s);
        } else {
            double q = s / a->boundary;
            sat = q > 1.0 ? 1.0 : (q < -1.0 ? -1.0 : q);
        }
        r = -a->k * sat - a->zeta * s;
    } else {
        double w;
        if (get_float(a->reaching, S_W, &w) < 0)
            return -1;
        r = -a->alpha * sqrt(fabs(s)) * sgn(s) + w;
    }
    if (set_float(a->axis, S_S, s) < 0 || set_float(a->axis, S_DRIFT, drift) < 0 ||
        set_float(a->axis, S_R, r) < 0)
        return -1;
    *v = r - drift;
    *drift_out = drift;
    *r_out = r;
    *s_out = s;
    return 0;
}

static int axis_advance(const Axis *a, double e, double s, double dt, int saturated)
{
    if (a->uses_integral) {
        double z;
        if (get_float(a->axis, S_Z, &z) < 0 ||
            set_float(a->axis, S_Z, z + (saturated ? 0.0 : e * dt)) < 0)
            return -1;
    }
    if (a->law == SUPER_TWISTING) {
        double w;
        if (get_float(a->reaching, S_W, &w) < 0 ||
            set_float(a->reaching, S_W, w - a->w_beta * sgn(s) * dt) < 0)
            return -1;
    }
    return 0;
}

/* -- Controller.update ------------------------------------------------------------------ */

/* update(controller, dt, x, ref); the controller is passed, not held: no reference cycle */
static PyObject *Law_update(Law *k, PyObject *const *args, Py_ssize_t nargs)
{
    double dt, x[7], m[7], ref[2][4], off[2];
    if (nargs != 4) {
        PyErr_Format(PyExc_TypeError, "update(controller, dt, x, ref): 4 arguments, got %zd",
                     nargs);
        return NULL;
    }
    PyObject *ctrl = args[0];
    args++;
    dt = PyFloat_AsDouble(args[0]);
    if (dt == -1.0 && PyErr_Occurred())
        return NULL;
    /* Controller._terms: the model terms at x, the error coordinates */
    PyObject *terms = PyObject_Vectorcall(k->terms, &args[1], 1, NULL);
    if (terms == NULL)
        return NULL;
    int bad = unpack(terms, "ddddddd:model terms", &m[0], &m[1], &m[2], &m[3], &m[4], &m[5],
                     &m[6]);
    Py_DECREF(terms);
    if (bad < 0 ||
        unpack(args[1], "ddddddd:x", &x[0], &x[1], &x[2], &x[3], &x[4], &x[5], &x[6]) < 0 ||
        unpack(args[2], "(dddd)(dddd):ref", &ref[0][0], &ref[0][1], &ref[0][2], &ref[0][3],
               &ref[1][0], &ref[1][1], &ref[1][2], &ref[1][3]) < 0)
        return NULL;
    double y1dd = m[0], y2dd = m[1], F1 = m[2], F2 = m[3], g11 = m[4], g21 = m[5], g22 = m[6];
    double E[2][3] = {{x[0] - ref[0][0], x[1] - ref[0][1], y1dd - ref[0][2]},
                      {x[2] - ref[1][0], x[3] - ref[1][1], y2dd - ref[1][2]}};
    double yddd[2] = {ref[0][3], ref[1][3]};
    const Axis *a1 = &k->axes[0], *a2 = &k->axes[1];
    double um = k->u_max;
    PyObject *offset = PyObject_GetAttr(ctrl, S_OFFSET);
    if (offset == NULL)
        return NULL;
    bad = unpack(offset, "dd:offset", &off[0], &off[1]);
    Py_DECREF(offset);
    if (bad < 0)
        return NULL;

    /* Controller._raw */
    double v1, v2, d1, d2, r1, r2, s1, s2, u1 = 0.0, u2 = 0.0, q = 0.0;
    if (axis_v(a1, E[0][0], E[0][1], E[0][2], &v1, &d1, &r1, &s1) < 0 ||
        divide(yddd[0] + v1 - F1, g11, &u1) < 0 ||
        divide(yddd[0] - d1 - F1, g11, &q) < 0 || set_item(ctrl, S_UEQ, 0, q) < 0 ||
        divide(r1, g11, &q) < 0 || set_item(ctrl, S_USW, 0, q) < 0)
        return NULL;
    double u1_cross = u1 + off[0];
    if (!a1->continuous)
        u1_cross -= q;
    u1_cross = clamp(u1_cross, um);
    if (axis_v(a2, E[1][0], E[1][1], E[1][2], &v2, &d2, &r2, &s2) < 0 ||
        divide(yddd[1] + v2 - F2 - g21 * u1_cross, g22, &u2) < 0 ||
        divide(yddd[1] - d2 - F2 - g21 * u1_cross, g22, &q) < 0 ||
        set_item(ctrl, S_UEQ, 1, q) < 0 ||
        divide(r2, g22, &q) < 0 || set_item(ctrl, S_USW, 1, q) < 0)
        return NULL;

    /* the clamp, the axes' integrals and states, the offset's decay */
    double w1 = u1 + off[0], w2 = u2 + off[1];
    double c1 = clamp(w1, um), c2 = clamp(w2, um);
    if (axis_advance(a1, E[0][0], s1, dt, w1 != c1) < 0 ||
        axis_advance(a2, E[1][0], s2, dt, w2 != c2) < 0)
        return NULL;
    if (off[0] != 0.0 || off[1] != 0.0) {
        double decay = exp(-dt / k->tau);
        double o1 = off[0] * decay, o2 = off[1] * decay;
        if (fabs(o1) < 1e-12 && fabs(o2) < 1e-12)
            o1 = o2 = 0.0;
        PyObject *list = Py_BuildValue("[dd]", o1, o2);
        if (list == NULL)
            return NULL;
        int rc = PyObject_SetAttr(ctrl, S_OFFSET, list);
        Py_DECREF(list);
        if (rc < 0)
            return NULL;
    }
    PyObject *u = Py_BuildValue("(dd)", c1, c2);
    if (u == NULL || PyObject_SetAttr(ctrl, S_U, u) < 0) {
        Py_XDECREF(u);
        return NULL;
    }
    return u;
}

/* -- construction -------------------------------------------------------------------------- */

static int gain(PyObject *obj, const char *name, double *out)
{
    PyObject *v = PyObject_GetAttrString(obj, name);
    if (v == NULL)
        return -1;
    if (!PyFloat_Check(v)) {
        PyErr_Format(GainNotFloat, "%s: a float gain expected", name);
        Py_DECREF(v);
        return -1;
    }
    *out = PyFloat_AS_DOUBLE(v);
    Py_DECREF(v);
    return 0;
}

static int flag(PyObject *obj, const char *name, int *out)
{
    PyObject *v = PyObject_GetAttrString(obj, name);
    if (v == NULL)
        return -1;
    *out = PyObject_IsTrue(v);
    Py_DECREF(v);
    return *out < 0 ? -1 : 0;
}

/* A surface or reaching law's kind: its name on the Python side, its enum, and its gains
 * (attribute names on the Python object, the Axis fields they fill). */
typedef struct {
    const char *name;
    int kind;
    const char *keys[9];            /* NULL-terminated */
    size_t slots[8];
} Form;

#define AX(f) offsetof(Axis, f)
static const Form SURFACES[] = {
    {"linear", LINEAR, {"c1", "c2", NULL}, {AX(c1), AX(c2)}},
    {"integral", INTEGRAL, {"a1", "a2", "a0", NULL}, {AX(c1), AX(c2), AX(ki)}},
    {"terminal", TERMINAL, {"c1", "c2", "beta", "gamma", "eps", "_a", "_b", "ki", NULL},
     {AX(c1), AX(c2), AX(beta), AX(gamma), AX(eps), AX(ta), AX(tb), AX(ki)}},
    {NULL, 0, {NULL}, {0}}};
static const Form REACHING[] = {
    {"sign", SIGN, {"k", NULL}, {AX(k)}},
    {"smooth", SMOOTH, {"eta", "zeta", "boundary", NULL}, {AX(k), AX(zeta), AX(boundary)}},
    {"super_twisting", SUPER_TWISTING, {"alpha", "beta", NULL}, {AX(alpha), AX(w_beta)}},
    {NULL, 0, {NULL}, {0}}};
#undef AX

/* the form called ``name`` among ``forms``: its kind into *kind, its gains from ``obj`` into
 * the axis; -1 with an exception for an unknown name or a gain that cannot be read */
static int read_form(Axis *a, PyObject *obj, const Form *forms, const char *name,
                     const char *what, int *kind)
{
    for (const Form *f = forms; f->name != NULL; f++) {
        if (strcmp(name, f->name) != 0)
            continue;
        *kind = f->kind;
        for (int i = 0; f->keys[i] != NULL; i++)
            if (gain(obj, f->keys[i], (double *)((char *)a + f->slots[i])) < 0)
                return -1;
        return 0;
    }
    PyErr_Format(PyExc_ValueError, "unknown %s %s", what, name);
    return -1;
}

/* an axis from its surface and reaching kinds (named by the Python side) and their gains */
static int read_axis(Axis *a, PyObject *axis, const char *surface, const char *law)
{
    PyObject *sf = PyObject_GetAttrString(axis, "surface");
    PyObject *rc = PyObject_GetAttrString(axis, "reaching");
    a->ki = a->beta = a->gamma = a->eps = a->ta = a->tb = 0.0;
    a->k = a->zeta = a->boundary = a->alpha = a->w_beta = 0.0;
    int bad = sf == NULL || rc == NULL ||
              read_form(a, sf, SURFACES, surface, "surface", &a->surface) < 0 ||
              flag(sf, "uses_integral", &a->uses_integral) < 0 ||
              flag(rc, "continuous", &a->continuous) < 0 ||
              read_form(a, rc, REACHING, law, "reaching law", &a->law) < 0;
    Py_XDECREF(sf);
    if (bad) {
        Py_XDECREF(rc);
        return -1;
    }
    Py_INCREF(axis);
    a->axis = axis;
    a->reaching = rc;
    return 0;
}

static void Law_clear(Law *k)
{
    Py_CLEAR(k->terms);
    for (int i = 0; i < 2; i++) {
        Py_CLEAR(k->axes[i].axis);
        Py_CLEAR(k->axes[i].reaching);
    }
}

static const char *const KEYWORDS[] = {"terms", "axes", "kinds", "u_max", "bumpless_tau", NULL};

static int Law_init(Law *k, PyObject *args, PyObject *kwargs)
{
    PyObject *terms, *ax1, *ax2;
    const char *s1, *l1, *s2, *l2;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "$O(OO)(ssss)dd", (char **)KEYWORDS, &terms,
                                     &ax1, &ax2, &s1, &l1, &s2, &l2, &k->u_max, &k->tau))
        return -1;
    if (!PyCallable_Check(terms)) {
        PyErr_SetString(PyExc_TypeError, "terms: a callable expected");
        return -1;
    }
    Law_clear(k);
    if (read_axis(&k->axes[0], ax1, s1, l1) < 0 || read_axis(&k->axes[1], ax2, s2, l2) < 0) {
        Law_clear(k);
        return -1;
    }
    Py_INCREF(terms);
    k->terms = terms;
    return 0;
}

static void Law_dealloc(Law *k)
{
    Law_clear(k);
    Py_TYPE(k)->tp_free((PyObject *)k);
}

static PyMethodDef Law_methods[] = {
    {"update", (PyCFunction)(void (*)(void))Law_update, METH_FASTCALL,
     "update(controller, dt, x, ref) -> (u1, u2), as Controller.update; the state is the "
     "controller's"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject LawType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "trms_control._kernels.SlidingModeLaw",
    .tp_basicsize = sizeof(Law),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Two axes' surfaces and reaching laws, their gains read once "
              "(trms_control.laws.Controller builds it).",
    .tp_methods = Law_methods,
    .tp_init = (initproc)Law_init,
    .tp_dealloc = (destructor)Law_dealloc,
    .tp_new = PyType_GenericNew,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_kernels", "The sliding-mode controller's period, compiled.", -1,
    NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__kernels(void)
{
    const char *names[] = {"z", "s", "drift", "r", "w", "u", "u_eq", "u_sw", "offset"};
    PyObject **slots[] = {&S_Z, &S_S, &S_DRIFT, &S_R, &S_W, &S_U, &S_UEQ, &S_USW, &S_OFFSET};
    for (int i = 0; i < 9; i++) {
        *slots[i] = PyUnicode_InternFromString(names[i]);
        if (*slots[i] == NULL)
            return NULL;
    }
    if (PyType_Ready(&LawType) < 0)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    GainNotFloat = PyErr_NewException("trms_control._kernels.GainNotFloat", PyExc_TypeError,
                                      NULL);
    if (GainNotFloat == NULL || PyModule_AddObjectRef(m, "GainNotFloat", GainNotFloat) < 0 ||
        PyModule_AddObjectRef(m, "SlidingModeLaw", (PyObject *)&LawType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
