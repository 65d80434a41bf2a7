/* A batch of independent runs of the TRMS model (trms_analysis.identification's shooting
 * segments), compiled: RK4 over LANES runs at a time, each statement of the generated rhs
 * (_lanes.h, from trms_plant/dynamics.py by trms_plant.codegen) a loop over the runs that the
 * compiler turns into vector instructions, sin, cos and tanh the vector forms of the C
 * library (glibc's libmvec; an AVX2 clone where the processor has it, SSE2 otherwise).
 *
 * Unlike _kernels.c (one run, CPython's bits), this is not bit-for-bit Python: the vector sin,
 * cos and tanh may differ from the scalar ones in the last bits (within 4 ulp); the rest is IEEE
 * double arithmetic without fused multiply-adds, in Python's order. Every run goes through the
 * vector code whatever its place in the batch (a block's free lanes are padded), so a run's
 * result does not depend on the batch around it or on how the runs are split over threads.
 *
 * Optional, as _kernels.c: without it trms_plant.model.simulate_batch runs numpy's batch form.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define LANES 16
#define NCONST 22
#define LANES_ALIGNED(p) p = __builtin_assume_aligned(p, 64)
#define LANES_TARGETS __attribute__((target_clones("avx2", "default")))

/* the vector forms of the C library's functions (glibc declares them only under -ffast-math,
 * which this module is not built with) */
__attribute__((simd("notinbranch"))) double sin(double);
__attribute__((simd("notinbranch"))) double cos(double);
__attribute__((simd("notinbranch"))) double tanh(double);

#include "_lanes.h"

typedef struct {
    double k[NCONST * LANES], x[7 * LANES], y[7 * LANES], a[7 * LANES], b[7 * LANES];
    double c[7 * LANES], e[7 * LANES], u1[LANES], u2[LANES], big[LANES];
} Block __attribute__((aligned(64)));

/* One RK4 step of ``h`` over the block's lanes, inputs held (the scalar kernel's order) */
LANES_TARGETS static void rk4_lanes(Block *w, RhsLanesFn rhs, double h)
{
    const double h2 = 0.5 * h, h6 = h / 6.0;
    rhs(w->k, w->x, w->u1, w->u2, w->a, w->big);
    for (int i = 0; i < 7 * LANES; i++)
        w->y[i] = w->x[i] + h2 * w->a[i];
    rhs(w->k, w->y, w->u1, w->u2, w->b, w->big);
    for (int i = 0; i < 7 * LANES; i++)
        w->y[i] = w->x[i] + h2 * w->b[i];
    rhs(w->k, w->y, w->u1, w->u2, w->c, w->big);
    for (int i = 0; i < 7 * LANES; i++)
        w->y[i] = w->x[i] + h * w->c[i];
    rhs(w->k, w->y, w->u1, w->u2, w->e, w->big);
    for (int i = 0; i < 7 * LANES; i++)
        w->x[i] = w->x[i] + h6 * (w->a[i] + 2.0 * (w->b[i] + w->c[i]) + w->e[i]);
}

/* A C-contiguous float64 buffer of n values (writable if asked); -1 with an exception set */
static int doubles(PyObject *obj, Py_buffer *view, Py_ssize_t n, int writable, const char *what)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT
                           | (writable ? PyBUF_WRITABLE : 0)) < 0)
        return -1;
    if (view->itemsize != 8 || view->format == NULL || strcmp(view->format, "d") != 0
            || view->len != n * 8) {
        PyErr_Format(PyExc_ValueError, "%s: %zd contiguous float64 values expected", what, n);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* Runs b0 <= b < b0 + n (n <= LANES) of B: the block's lanes n.. repeat run b0 + n - 1;
 * each lane's voltage rows (of J steps) from rows[b] of the tables u1s, u2s */
static void load(Block *w, const double *c, const double *xs, Py_ssize_t B, Py_ssize_t b0,
                 int n, const long long *rows, const double *u1s, const double *u2s,
                 Py_ssize_t J, const double **r1, const double **r2)
{
    for (int l = 0; l < LANES; l++) {
        Py_ssize_t b = b0 + (l < n ? l : n - 1);
        for (int i = 0; i < NCONST; i++)
            w->k[i * LANES + l] = c[i * B + b];
        for (int i = 0; i < 7; i++)
            w->x[i * LANES + l] = xs[i * B + b];
        w->big[l] = 0.0;
        r1[l] = u1s + rows[b] * J;
        r2[l] = u2s + rows[b] * J;
    }
}

/* A C-contiguous int64 buffer of n values; -1 with an exception set */
static int int64s(PyObject *obj, Py_buffer *view, Py_ssize_t n, const char *what)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return -1;
    const char *f = view->format;
    if (f != NULL && (*f == '@' || *f == '='))
        f++;
    if (view->itemsize != 8 || f == NULL || (strcmp(f, "q") != 0 && strcmp(f, "l") != 0)
            || view->len != n * 8) {
        PyErr_Format(PyExc_ValueError, "%s: %zd contiguous int64 values expected", what, n);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* simulate_batch(consts, variant, x, v1, v2, rows, h, out, B, J, U, b0, b1): runs
 * b0 <= b < b1 of B independent runs of J RK4 steps of the generated rhs of ``variant``
 * (RHS_INDEX), run b with the constants consts[:, b] (RHS_CONSTANTS' order), from x[:, b],
 * the voltages v1[rows[b], j], v2[rows[b], j] held over step j (v1, v2: U rows of J, shared by
 * the runs that drive the same voltages), no disturbance; out[b, j, 0] and out[b, j, 1] the
 * pitch and the yaw after step j, x[:, b] the final state. ValueError ("math domain error")
 * if a sin or cos met an infinite argument. The GIL is released while it runs: separate
 * ranges of the same arrays may run on separate threads. */
static PyObject *simulate_batch(PyObject *Py_UNUSED(self), PyObject *args)
{
    PyObject *oc, *ox, *o1, *o2, *orows, *oo;
    int variant;
    double h;
    Py_ssize_t B, J, U, b0, b1;
    if (!PyArg_ParseTuple(args, "OiOOOOdOnnnnn", &oc, &variant, &ox, &o1, &o2, &orows, &h, &oo,
                          &B, &J, &U, &b0, &b1))
        return NULL;
    if (variant < 0 || variant >= (int)(sizeof(RHS_LANES) / sizeof(RHS_LANES[0])) || B < 0
            || J < 0 || U < 0 || b0 < 0 || b1 < b0 || b1 > B) {
        PyErr_SetString(PyExc_ValueError, "simulate_batch: variant, B, J or the range out of range");
        return NULL;
    }
    Py_buffer v[5];
    PyObject *objs[5] = {oc, ox, o1, o2, oo};
    const Py_ssize_t sizes[5] = {NCONST * B, 7 * B, U * J, U * J, 2 * J * B};
    const int writable[5] = {0, 1, 0, 0, 1};
    const char *names[5] = {"consts", "x", "v1", "v2", "out"};
    for (int i = 0; i < 5; i++) {
        if (doubles(objs[i], &v[i], sizes[i], writable[i], names[i]) < 0) {
            while (i-- > 0)
                PyBuffer_Release(&v[i]);
            return NULL;
        }
    }
    Py_buffer vr;
    if (int64s(orows, &vr, B, "rows") < 0) {
        for (int i = 0; i < 5; i++)
            PyBuffer_Release(&v[i]);
        return NULL;
    }
    const long long *rows = vr.buf;
    for (Py_ssize_t b = b0; b < b1; b++) {
        if (rows[b] < 0 || rows[b] >= U) {
            PyErr_Format(PyExc_ValueError, "rows: run %zd's row %lld outside 0..%zd", b,
                         rows[b], U - 1);
            PyBuffer_Release(&vr);
            for (int i = 0; i < 5; i++)
                PyBuffer_Release(&v[i]);
            return NULL;
        }
    }
    const double *c = v[0].buf, *u1s = v[2].buf, *u2s = v[3].buf;
    const double *r1[LANES], *r2[LANES];
    double *xs = v[1].buf, *out = v[4].buf;
    RhsLanesFn rhs = RHS_LANES[variant];
    int bad = 0;
    Block *w = NULL;
    Py_BEGIN_ALLOW_THREADS
    if (posix_memalign((void **)&w, 64, sizeof(Block)) != 0)
        w = NULL;
    for (Py_ssize_t s = b0; w != NULL && s < b1 && !bad; s += LANES) {
        const int n = (int)(b1 - s < LANES ? b1 - s : LANES);
        load(w, c, xs, B, s, n, rows, u1s, u2s, J, r1, r2);
        for (Py_ssize_t j = 0; j < J; j++) {
            for (int l = 0; l < LANES; l++) {
                w->u1[l] = r1[l][j];
                w->u2[l] = r2[l][j];
            }
            rk4_lanes(w, rhs, h);
            for (int l = 0; l < n; l++) {
                double *o = out + ((s + l) * J + j) * 2;
                o[0] = w->x[0 * LANES + l];
                o[1] = w->x[2 * LANES + l];
            }
        }
        for (int l = 0; l < n; l++) {
            bad |= isinf(w->big[l]) != 0;
            for (int i = 0; i < 7; i++)
                xs[i * B + s + l] = w->x[i * LANES + l];
        }
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&vr);
    for (int i = 0; i < 5; i++)
        PyBuffer_Release(&v[i]);
    if (w == NULL && b1 > b0)
        return PyErr_NoMemory();
    free(w);
    if (bad) {
        PyErr_SetString(PyExc_ValueError, "math domain error");
        return NULL;
    }
    Py_RETURN_NONE;
}

static PyMethodDef module_methods[] = {
    {"simulate_batch", simulate_batch, METH_VARARGS,
     "simulate_batch(consts, variant, x, v1, v2, rows, h, out, B, J, U, b0, b1): runs b0..b1 "
     "of B, J RK4 steps each, over vector lanes, run b's voltages rows[b] of v1, v2"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_batch", "A batch of TRMS model runs, compiled over vector lanes.",
    -1, module_methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__batch(void)
{
    return PyModule_Create(&module);
}
