/* Python's float, for the compiled controller period (_kernels.c, its one includer): the
 * arithmetic of trms_common.arith and of float as Python does it (the same bits, the same
 * exceptions), and the reading and writing of the Python objects' float state. Built as
 * _kernels.c is: without fused multiply-adds or fast-math, the C library's pow as float's. */
#ifndef TRMS_CONTROL_PYFLOAT_H
#define TRMS_CONTROL_PYFLOAT_H

#include <Python.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>

/* -- the arithmetic of trms_common.arith and float, as Python does it ---------------------- */

static double sgn(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

static double clamp(double v, double limit)
{
    return v > limit ? limit : (v < -limit ? -limit : v);
}

/* a / b, refused as float division refuses it */
static int divide(double a, double b, double *out)
{
    if (b == 0.0) {
        PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
        return -1;
    }
    *out = a / b;
    return 0;
}

/* iv ** iw as CPython's float power: the ordinary case here, the rest through Python itself */
static int power(double iv, double iw, double *out)
{
    int negate = 0;
    if (iw == 0.0) {
        *out = 1.0;
        return 0;
    }
    if (isnan(iv)) {
        *out = iv;
        return 0;
    }
    if (!isfinite(iw) || !isfinite(iv) || iv == 0.0 || (iv < 0.0 && iw != floor(iw))) {
        PyObject *a = PyFloat_FromDouble(iv), *b = PyFloat_FromDouble(iw), *r = NULL;
        if (a != NULL && b != NULL)
            r = PyNumber_Power(a, b, Py_None);
        Py_XDECREF(a);
        Py_XDECREF(b);
        if (r == NULL)
            return -1;
        *out = PyFloat_AsDouble(r);
        Py_DECREF(r);
        return PyErr_Occurred() ? -1 : 0;
    }
    if (iv < 0.0) {                 /* an integer exponent: |iv| ** iw, negated if it is odd */
        iv = -iv;
        negate = fmod(fabs(iw), 2.0) == 1.0;
    }
    if (iv == 1.0) {
        *out = negate ? -1.0 : 1.0;
        return 0;
    }
    errno = 0;
    double r = pow(iv, iw);
    if (isinf(r)) {
        errno = ERANGE;
        PyErr_SetFromErrno(PyExc_OverflowError);
        return -1;
    }
    *out = negate ? -r : r;
    return 0;
}

/* -- reading and writing the Python objects' state ---------------------------------------- */

static int get_float(PyObject *obj, PyObject *name, double *out)
{
    PyObject *v = PyObject_GetAttr(obj, name);
    if (v == NULL)
        return -1;
    *out = PyFloat_AsDouble(v);
    Py_DECREF(v);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int set_float(PyObject *obj, PyObject *name, double v)
{
    PyObject *f = PyFloat_FromDouble(v);
    if (f == NULL)
        return -1;
    int rc = PyObject_SetAttr(obj, name, f);
    Py_DECREF(f);
    return rc;
}

/* obj.name[i] = v (the controller's u_eq and u_sw lists, set item by item as Python does) */
static int set_item(PyObject *obj, PyObject *name, Py_ssize_t i, double v)
{
    PyObject *seq = PyObject_GetAttr(obj, name);
    if (seq == NULL)
        return -1;
    PyObject *f = PyFloat_FromDouble(v);
    int rc = f == NULL ? -1 : PySequence_SetItem(seq, i, f);
    Py_XDECREF(f);
    Py_DECREF(seq);
    return rc;
}

/* a sequence's numbers, as Python unpacks it: PyArg_ParseTuple's format over its items */
static int unpack(PyObject *seq, const char *format, ...)
{
    PyObject *t = PySequence_Tuple(seq);
    if (t == NULL)
        return -1;
    va_list va;
    va_start(va, format);
    int ok = PyArg_VaParse(t, format, va);
    va_end(va);
    Py_DECREF(t);
    return ok ? 0 : -1;
}

#endif
