/*
 * The FMUs' per-step kernels of robotics/ in C (robotics/compiled.py says when they run):
 *
 *  - robotics/irb2000.py: forward kinematics rows (_rows_at), joint rates by the
 *    spherical-wrist structure (joint_rates), the IK solution nearest to a configuration
 *    (_nearest, with _arm_solutions, _wrist_solutions, _residual_t6 and _fit), and the
 *    controllers' chain after the law (robotics/forcectl.py, joint_references_floats);
 *  - robotics/irb6.py: forward kinematics rows (fk_rows);
 *  - robotics/frames.py: quat_from_rows, rows_from_quat;
 *  - robotics/wrench.py: beam_displacement_floats (with contact_displacement_floats and
 *    rotvec_from_rows of robotics/frames.py);
 *  - robotics/plant.py: first_order_step_floats, saturate_floats.
 *
 * Each function makes the Python function's floating-point operations in the Python
 * function's order, so that it returns the same bits:
 *
 *  - compiled with -ffp-contract=off (no fused multiply-add) and -fno-builtin (cos and
 *    sin of one angle are not merged into one sincos call);
 *  - cos, sin, atan2, acos, sqrt and expm1 are the C library's, which Python's math
 *    module calls; math.hypot is Python's own algorithm, so it is called through Python;
 *  - round() is nearbyint (both round half to even), and an integer-valued result that
 *    is -0.0 is made +0.0, as Python's int 0 would be; max(a, b) and min(a, b) keep a
 *    unless b is greater (smaller), as Python's do.
 *
 * Anything the Python function would treat otherwise (a value that is not a finite
 * float, a sequence of another length, an unreachable pose, a pose whose every solution
 * violates the limits, a zero quaternion) makes the function return None, and the Python
 * code runs, which raises or answers as it always did. The constants come from the
 * Python modules (configure_irb2000, configure_irb6), so that they are written once.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#define VERSION 3

static double A2, A3, D1, D4, TOOL_ROT, WCP_TO_TCP, A2_SQ, L3, L3_SQ, TWO_A2_L3, BETA3;
static double HALF_PI, PI_, TWO_PI, CT, ST, ARM_TOL, WRIST_TOL, LIMIT_SLACK, SIGMA_SHIFT;
static PyObject *py_hypot; /* math.hypot */
static int configured;

/* The status of a computation: 0 so far so good; DECLINED where Python's code raises
 * (it runs and says why); ERROR on a Python error (an exception is set). */
enum { DECLINED = 1, ERROR = -1 };

static inline void decline_unless_finite(double x, int *st)
{
    if (!isfinite(x) && *st == 0)
        *st = DECLINED;
}

/* Python's round(x) of a float, as a float: half to even, and 0 for -0. Python raises for
 * an infinity or a NaN: *st says so. */
static inline double round_even(double x, int *st)
{
    decline_unless_finite(x, st);
    return nearbyint(x) + 0.0;
}

/* Python's math.ceil and math.floor, as floats (they raise as round does). */
static inline double ceil_int(double x, int *st)
{
    decline_unless_finite(x, st);
    return ceil(x) + 0.0;
}

static inline double floor_int(double x, int *st)
{
    decline_unless_finite(x, st);
    return floor(x) + 0.0;
}

/* Python's math.hypot(x, y); *st = ERROR on a Python error. */
static double hypot_py(double x, double y, int *st)
{
    PyObject *args[2], *r;
    double v;
    args[0] = PyFloat_FromDouble(x);
    args[1] = PyFloat_FromDouble(y);
    r = (args[0] && args[1]) ? PyObject_Vectorcall(py_hypot, args, 2, NULL) : NULL;
    Py_XDECREF(args[0]);
    Py_XDECREF(args[1]);
    if (r == NULL) {
        *st = ERROR;
        return 0.0;
    }
    v = PyFloat_AsDouble(r);
    Py_DECREF(r);
    if (v == -1.0 && PyErr_Occurred())
        *st = ERROR;
    return v;
}

/* _fk_core of irb2000.py: out[0..27] in the order of its tuple. */
static void fk_core(const double q[6], double out[28])
{
    double c1 = cos(q[0]), s1 = sin(q[0]);
    double c2 = cos(q[1]), s2 = sin(q[1]);
    double c3 = cos(q[2]), s3 = sin(q[2]);
    double c4 = cos(q[3]), s4 = sin(q[3]);
    double c5 = cos(q[4]), s5 = sin(q[4]);
    double c6t = cos(q[5] + TOOL_ROT), s6t = sin(q[5] + TOOL_ROT);
    double w11 = c4 * c5 * c6t - s4 * s6t;
    double w21 = s4 * c5 * c6t + c4 * s6t;
    double w31 = s5 * c6t;
    double w12 = -c4 * c5 * s6t - s4 * c6t;
    double w22 = -s4 * c5 * s6t + c4 * c6t;
    double w32 = -s5 * s6t;
    double w13 = -c4 * s5;
    double w23 = -s4 * s5;
    double w33 = c5;
    double x3x = c1 * s3, x3y = s1 * s3, x3z = c3;
    double y3x = s1, y3y = -c1;
    double z3x = c1 * c3, z3y = s1 * c3, z3z = -s3;
    double u = A2 * s2 + A3 * s3 + D4 * c3;
    out[0] = x3x * w11 + y3x * w21 + z3x * w31;
    out[1] = x3y * w11 + y3y * w21 + z3y * w31;
    out[2] = x3z * w11 + z3z * w31;
    out[3] = x3x * w12 + y3x * w22 + z3x * w32;
    out[4] = x3y * w12 + y3y * w22 + z3y * w32;
    out[5] = x3z * w12 + z3z * w32;
    out[6] = x3x * w13 + y3x * w23 + z3x * w33;
    out[7] = x3y * w13 + y3y * w23 + z3y * w33;
    out[8] = x3z * w13 + z3z * w33;
    out[9] = c1 * u;
    out[10] = s1 * u;
    out[11] = D1 + A2 * c2 + A3 * c3 - D4 * s3;
    out[12] = c1; out[13] = s1; out[14] = c2; out[15] = s2;
    out[16] = x3x; out[17] = x3y; out[18] = x3z; out[19] = y3x; out[20] = y3y;
    out[21] = z3x; out[22] = z3y; out[23] = z3z;
    out[24] = c4; out[25] = s4; out[26] = s5; out[27] = c5;
}

/* n doubles from the arguments; 0 (no exception) when one is not a finite number. */
static int finite_args(PyObject *const *args, Py_ssize_t n, double *out)
{
    for (Py_ssize_t i = 0; i < n; i++) {
        if (!PyFloat_CheckExact(args[i])) /* a float subclass, an int ...: Python's code */
            return 0;
        out[i] = PyFloat_AS_DOUBLE(args[i]);
        if (!isfinite(out[i]))
            return 0;
    }
    return 1;
}

/* Exactly n exact floats (any values) from a list or tuple; 0 (no exception) otherwise. */
static int float_seq(PyObject *seq, Py_ssize_t n, double *out)
{
    if (!(PyList_CheckExact(seq) || PyTuple_CheckExact(seq)) || PySequence_Fast_GET_SIZE(seq) != n)
        return 0;
    PyObject *const *items = PySequence_Fast_ITEMS(seq);
    for (Py_ssize_t i = 0; i < n; i++) {
        if (!PyFloat_CheckExact(items[i]))
            return 0;
        out[i] = PyFloat_AS_DOUBLE(items[i]);
    }
    return 1;
}

/* Exactly n finite floats from a list or tuple; 0 (no exception) otherwise. */
static int finite_seq(PyObject *seq, Py_ssize_t n, double *out)
{
    if (!(PyList_CheckExact(seq) || PyTuple_CheckExact(seq)) || PySequence_Fast_GET_SIZE(seq) != n)
        return 0;
    return finite_args(PySequence_Fast_ITEMS(seq), n, out);
}

/* A new list (as_list) or tuple of the n floats v. */
static PyObject *floats_new(const double *v, Py_ssize_t n, int as_list)
{
    PyObject *t = as_list ? PyList_New(n) : PyTuple_New(n);
    if (t == NULL)
        return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        if (as_list)
            PyList_SET_ITEM(t, i, f);
        else
            PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

#define float_tuple(v, n) floats_new((v), (n), 0)
#define float_list(v, n) floats_new((v), (n), 1)

/* (list of the na floats a, list of the nb floats b) */
static PyObject *two_lists(const double *a, Py_ssize_t na, const double *b, Py_ssize_t nb)
{
    PyObject *x = float_list(a, na), *y = NULL, *out = NULL;
    if (x != NULL && (y = float_list(b, nb)) != NULL)
        out = PyTuple_Pack(2, x, y);
    Py_XDECREF(x);
    Py_XDECREF(y);
    return out;
}

static int check_configured(void)
{
    if (!configured)
        PyErr_SetString(PyExc_RuntimeError, "robotics._kernels: configure_irb2000() not called");
    return configured;
}

/* rows_at(q1, ..., q6, offset): _rows_at's 12 floats, or None. */
static PyObject *rows_at(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double a[7], c[28];
    if (!check_configured())
        return NULL;
    if (nargs != 7 || !finite_args(args, 7, a))
        Py_RETURN_NONE;
    fk_core(a, c);
    double off = a[6];
    double rows[12] = {c[0], c[3], c[6], c[9] + off * c[6],
                       c[1], c[4], c[7], c[10] + off * c[7],
                       c[2], c[5], c[8], c[11] + off * c[8]};
    return float_tuple(rows, 12);
}

/* _solve3: x of [c1 c2 c3] x = b and ||inverse||_F (inf when singular). */
static double solve3(const double c1[3], const double c2[3], const double c3[3],
                     const double b[3], double x[3])
{
    double ax = c1[0], ay = c1[1], az = c1[2];
    double bx = c2[0], by = c2[1], bz = c2[2];
    double cx = c3[0], cy = c3[1], cz = c3[2];
    double p1 = by * cz - bz * cy, p2 = bz * cx - bx * cz, p3 = bx * cy - by * cx;
    double q1 = cy * az - cz * ay, q2 = cz * ax - cx * az, q3 = cx * ay - cy * ax;
    double s1 = ay * bz - az * by, s2 = az * bx - ax * bz, s3 = ax * by - ay * bx;
    double det = ax * p1 + ay * p2 + az * p3;
    if (det == 0.0 || !isfinite(det)) {
        x[0] = x[1] = x[2] = NAN;
        return INFINITY;
    }
    double u = b[0], v = b[1], w = b[2];
    x[0] = (p1 * u + p2 * v + p3 * w) / det;
    x[1] = (q1 * u + q2 * v + q3 * w) / det;
    x[2] = (s1 * u + s2 * v + s3 * w) / det;
    double norm2 = (p1 * p1 + p2 * p2 + p3 * p3) + (q1 * q1 + q2 * q2 + q3 * q3) +
                   (s1 * s1 + s2 * s2 + s3 * s3);
    return sqrt(norm2) / fabs(det);
}

/* joint_rates of irb2000.py: out[6] and the lower bound of sigma_min. */
static double joint_rates_core(const double q[6], const double twist[6], double out[6])
{
    double c[28];
    fk_core(q, c);
    double vx = twist[0], vy = twist[1], vz = twist[2], ox = twist[3], oy = twist[4];
    double oz = twist[5];
    double zx = c[6], zy = c[7], zz = c[8], wx = c[9], wy = c[10], wz = c[11];
    double c1 = c[12], s1 = c[13], c2 = c[14], s2 = c[15];
    double x3x = c[16], x3y = c[17], x3z = c[18], y3x = c[19], y3y = c[20];
    double z3x = c[21], z3y = c[22], z3z = c[23], c4 = c[24], s4 = c[25], s5 = c[26];
    double c5 = c[27];
    double a1x = -s1, a1y = c1;
    double ex = A2 * c1 * s2, ey = A2 * s1 * s2, ez = A2 * c2;
    double dx = wx - ex, dy = wy - ey, dz = wz - D1 - ez;
    double j1[3] = {-wy, wx, 0.0};
    double j2[3] = {a1y * ez, -a1x * ez, a1x * ey - a1y * ex};
    double j3[3] = {a1y * dz, -a1x * dz, a1x * dy - a1y * dx};
    double rx = WCP_TO_TCP * zx, ry = WCP_TO_TCP * zy, rz = WCP_TO_TCP * zz;
    double v_wcp[3] = {vx - (oy * rz - oz * ry), vy - (oz * rx - ox * rz),
                       vz - (ox * ry - oy * rx)};
    double an = solve3(j1, j2, j3, v_wcp, out);
    double z3[3] = {z3x, z3y, z3z};
    double z4[3] = {s4 * x3x - c4 * y3x, s4 * x3y - c4 * y3y, s4 * x3z};
    double z5[3] = {-c4 * s5 * x3x - s4 * s5 * y3x + c5 * z3x,
                    -c4 * s5 * x3y - s4 * s5 * y3y + c5 * z3y, -c4 * s5 * x3z + c5 * z3z};
    double w_wrist[3] = {ox - out[2] * a1x, oy - out[2] * a1y, oz - out[0]};
    double bn = solve3(z3, z4, z5, w_wrist, out + 3);
    return SIGMA_SHIFT * (1.0 - 1e-9) / sqrt(an * an + bn * bn + 2.0 * an * an * bn * bn);
}

/* (list of 6 floats, float) */
static PyObject *list_and_float(const double *v, double x)
{
    PyObject *list = float_list(v, 6), *f = NULL, *r = NULL;
    if (list != NULL && (f = PyFloat_FromDouble(x)) != NULL)
        r = PyTuple_Pack(2, list, f);
    Py_XDECREF(list);
    Py_XDECREF(f);
    return r;
}

/* joint_rates(q1, ..., q6, vx, vy, vz, ox, oy, oz): ([qd1, ..., qd6], sigma_lower) or None. */
static PyObject *joint_rates(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double a[12], out[6];
    if (!check_configured())
        return NULL;
    if (nargs != 12 || !finite_args(args, 12, a))
        Py_RETURN_NONE;
    double bound = joint_rates_core(a, a + 6, out);
    return list_and_float(out, bound);
}

/* _arm_solutions: up to 4 (t1, t2, t3) in arm[][3]; the count, or 0 when unreachable. */
static int arm_solutions(double px, double py, double pz, double r13, double r23, double r33,
                         double arm[4][3], int *st)
{
    double wx = px - WCP_TO_TCP * r13, wy = py - WCP_TO_TCP * r23, wz = pz - WCP_TO_TCP * r33;
    double r = hypot_py(wx, wy, st);
    double t1 = r < ARM_TOL ? 0.0 : atan2(wy, wx);
    double c1 = cos(t1), s1 = sin(t1);
    double u = c1 * wx + s1 * wy;
    double v = D1 - wz;
    double dist2 = u * u + v * v;
    double cg = (dist2 - A2_SQ - L3_SQ) / TWO_A2_L3;
    if (cg > 1.0 + 1e-12 || cg < -1.0 - 1e-12)
        return 0;
    cg = cg > -1.0 ? cg : -1.0; /* min(1.0, max(-1.0, cg)) */
    cg = cg < 1.0 ? cg : 1.0;
    double g0 = acos(cg);
    double e = A2 + L3 * cg;
    double g[2] = {g0, -g0};
    double k[2] = {atan2(L3 * sin(g0), e), 0.0};
    int n_elbows = 1;
    if (g0 > 0.0) {
        k[1] = atan2(L3 * sin(-g0), e);
        n_elbows = 2;
    }
    double shoulder[2] = {t1, t1 <= 0.0 ? t1 + PI_ : t1 - PI_};
    double base[2] = {atan2(v, u), atan2(v, -u)};
    int n = 0;
    for (int s = 0; s < 2; s++)
        for (int j = 0; j < n_elbows; j++) {
            double phi2 = base[s] - k[j];
            arm[n][0] = shoulder[s];
            arm[n][1] = phi2 + HALF_PI;
            arm[n][2] = phi2 + g[j] - BETA3 + HALF_PI;
            n++;
        }
    return n;
}

static double residual_t6(double m11, double m21, double m31, double t4, double t5)
{
    double c4 = cos(t4), s4 = sin(t4), c5 = cos(t5), s5 = sin(t5);
    double a00 = c4 * m11 + s4 * m21;
    double a10 = -s4 * m11 + c4 * m21;
    return atan2(a10, c5 * a00 + s5 * m31);
}

/* _wrist_solutions with near45 = (n4, n6): up to 2 (t4, t5, t6); the count. */
static int wrist_solutions(double t1, double t3, const double *rot, double n4, double n6,
                           double wrist[2][3], int *st)
{
    double r11 = rot[0], r12 = rot[1], r13 = rot[2], r21 = rot[3], r22 = rot[4];
    double r23 = rot[5], r31 = rot[6], r32 = rot[7], r33 = rot[8];
    double c1 = cos(t1), s1 = sin(t1), c3 = cos(t3), s3 = sin(t3);
    double ax = c1 * s3, ay = s1 * s3, az = c3;
    double bx = s1, by = -c1, bz = 0.0;
    double cx = c1 * c3, cy = s1 * c3, cz = -s3;
    double m11 = CT * (ax * r11 + ay * r21 + az * r31) - ST * (ax * r12 + ay * r22 + az * r32);
    double m21 = CT * (bx * r11 + by * r21 + bz * r31) - ST * (bx * r12 + by * r22 + bz * r32);
    double m31 = CT * (cx * r11 + cy * r21 + cz * r31) - ST * (cx * r12 + cy * r22 + cz * r32);
    double m13 = ax * r13 + ay * r23 + az * r33;
    double m23 = bx * r13 + by * r23 + bz * r33;
    double m33 = cx * r13 + cy * r23 + cz * r33;
    double s5a = hypot_py(m13, m23, st);
    double t5 = atan2(s5a, m33);
    if (s5a < WRIST_TOL) {
        double total, sign;
        if (m33 > 0.0) {
            total = atan2(m21, m11);
            sign = 1.0;
        } else {
            total = atan2(-m21, -m11);
            sign = -1.0;
        }
        double target = n4 + sign * n6;
        total += TWO_PI * round_even((target - total) / TWO_PI, st);
        double t4 = n4 + 0.5 * (total - target);
        wrist[0][0] = t4;
        wrist[0][1] = t5;
        wrist[0][2] = residual_t6(m11, m21, m31, t4, t5);
        return 1;
    }
    double t4 = atan2(-m23, -m13);
    double t6 = residual_t6(m11, m21, m31, t4, t5);
    wrist[0][0] = t4;
    wrist[0][1] = t5;
    wrist[0][2] = t6;
    wrist[1][0] = t4 > 0.0 ? t4 - PI_ : t4 + PI_;
    wrist[1][1] = -t5;
    wrist[1][2] = t6 > 0.0 ? t6 - PI_ : t6 + PI_;
    return 2;
}

/* _fit: value + 2 pi k nearest to near within [lo, hi]; 0 when no k fits. A NaN makes
 * *st DECLINED (Python's round raises) before the clamps below, which would turn it into
 * a limit. */
static int fit(double value, double near, double lo, double hi, double *out, int *st)
{
    double v = value + TWO_PI * round_even((near - value) / TWO_PI, st);
    if (lo <= v && v <= hi) {
        *out = v;
        return 1;
    }
    double kmin = ceil_int((lo - LIMIT_SLACK - value) / TWO_PI, st);
    double kmax = floor_int((hi + LIMIT_SLACK - value) / TWO_PI, st);
    if (kmin > kmax)
        return 0;
    double k = round_even((near - value) / TWO_PI, st);
    k = k > kmin ? k : kmin; /* min(kmax, max(kmin, k)) */
    k = k < kmax ? k : kmax;
    double x = value + TWO_PI * k;
    x = x > lo ? x : lo; /* min(hi, max(lo, x)) */
    *out = x < hi ? x : hi;
    return 1;
}

/* _nearest of a validated pose (rotation row-major, then position) and near: 1 with the
 * solution in best, 0 when Python's code has to answer (no solution within the limits, or
 * a round, ceil or floor of an infinity or a NaN, where Python raises), -1 on a Python
 * error. lo and hi are NULL without limits. */
static int nearest_core(const double pose[12], const double n[6], const double *lo,
                        const double *hi, double best[6])
{
    int st = 0;
    const double *rot = pose;
    double arm[4][3];
    int n_arm = arm_solutions(pose[9], pose[10], pose[11], pose[2], pose[5], pose[8], arm, &st);
    if (st != 0 || n_arm == 0)
        return st == ERROR ? -1 : 0;
    /* order: (gap2, a, w1, w2, w3) sorted by gap2, then a (the list sort of tuples). */
    double gap[4], w[4][3];
    int order[4];
    for (int a = 0; a < n_arm; a++) {
        double d1, d2, d3;
        w[a][0] = arm[a][0] + TWO_PI * round_even((n[0] - arm[a][0]) / TWO_PI, &st);
        w[a][1] = arm[a][1] + TWO_PI * round_even((n[1] - arm[a][1]) / TWO_PI, &st);
        w[a][2] = arm[a][2] + TWO_PI * round_even((n[2] - arm[a][2]) / TWO_PI, &st);
        d1 = w[a][0] - n[0];
        d2 = w[a][1] - n[1];
        d3 = w[a][2] - n[2];
        gap[a] = d1 * d1 + d2 * d2 + d3 * d3;
        int j = a;
        while (j > 0 && gap[order[j - 1]] > gap[a]) { /* stable: ties keep a's order */
            order[j] = order[j - 1];
            j--;
        }
        order[j] = a;
    }
    int found = 0, best_a = 0, best_w = 0;
    double best_d = 0.0, best_gap = INFINITY;
    for (int i = 0; i < n_arm && st == 0; i++) { /* st != 0: Python raised there */
        int a = order[i];
        double gap2 = gap[a];
        if (sqrt(gap2) - 1e-6 > best_gap)
            break;
        double wrist[2][3];
        int n_wrist = wrist_solutions(arm[a][0], arm[a][2], rot, n[3], n[5], wrist, &st);
        if (st != 0)
            break;
        for (int k = 0; k < n_wrist; k++) {
            double fitted[6] = {w[a][0], w[a][1], w[a][2], 0.0, 0.0, 0.0};
            for (int j = 0; j < 3; j++)
                fitted[3 + j] = wrist[k][j] +
                                TWO_PI * round_even((n[3 + j] - wrist[k][j]) / TWO_PI, &st);
            double d4 = fitted[3] - n[3], d5 = fitted[4] - n[4], d6 = fitted[5] - n[5];
            double d = gap2 + d4 * d4 + d5 * d5 + d6 * d6;
            if (sqrt(d) - 1e-6 > best_gap)
                continue;
            if (lo != NULL) {
                int inside = 1;
                for (int j = 0; j < 6; j++)
                    inside = inside && lo[j] <= fitted[j] && fitted[j] <= hi[j];
                if (!inside) {
                    double sol[6] = {arm[a][0], arm[a][1], arm[a][2],
                                     wrist[k][0], wrist[k][1], wrist[k][2]};
                    int missing = 0;
                    for (int j = 0; j < 6; j++)
                        if (!(lo[j] <= fitted[j] && fitted[j] <= hi[j]) &&
                            !fit(sol[j], n[j], lo[j], hi[j], &fitted[j], &st))
                            missing = 1;
                    if (missing)
                        continue;
                    d = 0.0; /* sum((x - y) * (x - y) ...), left to right */
                    for (int j = 0; j < 6; j++)
                        d += (fitted[j] - n[j]) * (fitted[j] - n[j]);
                }
            }
            if (!found || d < best_d || (d == best_d && (a < best_a || (a == best_a && k < best_w)))) {
                found = 1;
                memcpy(best, fitted, 6 * sizeof best[0]);
                best_d = d;
                best_a = a;
                best_w = k;
                best_gap = sqrt(d);
            }
        }
    }
    return st == ERROR ? -1 : st == DECLINED ? 0 : found;
}

/* 6 limits each, or both None (*limited = 0); 0 when Python's code has to answer. */
static int limits_of(PyObject *lower, PyObject *upper, double lo[6], double hi[6], int *limited)
{
    *limited = lower != Py_None;
    if (*limited != (upper != Py_None))
        return 0;
    return !*limited || (finite_seq(lower, 6, lo) && finite_seq(upper, 6, hi));
}

/* nearest(pose, near, lower, upper): _nearest's solution as a list, or None when Python's
 * code has to answer (see the top of the file). pose: the 12 floats of a validated pose
 * (rotation row-major, then position); lower, upper: 6 floats each, or both None. */
static PyObject *nearest(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double pose[12], n[6], lo[6], hi[6], best[6];
    int limited;
    if (!check_configured())
        return NULL;
    if (nargs != 4 || !finite_seq(args[0], 12, pose) || !finite_seq(args[1], 6, n) ||
        !limits_of(args[2], args[3], lo, hi, &limited))
        Py_RETURN_NONE;
    int found = nearest_core(pose, n, limited ? lo : NULL, limited ? hi : NULL, best);
    if (found < 0)
        return NULL;
    if (found == 0)
        Py_RETURN_NONE;
    return float_list(best, 6);
}

/* rows_from_rotvec of robotics/frames.py (an angle that overflows, where Python's
 * math.sin raises, gives NaN rows). */
static void rows_from_rotvec(double rx, double ry, double rz, double d[9])
{
    double angle = sqrt(rx * rx + ry * ry + rz * rz);
    if (angle < 1e-12) {
        double r[9] = {1.0, -rz, ry, rz, 1.0, -rx, -ry, rx, 1.0};
        memcpy(d, r, sizeof r);
        return;
    }
    double x = rx / angle, y = ry / angle, z = rz / angle;
    double s = sin(angle), c = 1.0 - cos(angle);
    double xx = x * x, yy = y * y, zz = z * z, xy = x * y, xz = x * z, yz = y * z;
    double r[9] = {1.0 + c * (-yy - zz), -s * z + c * xy, s * y + c * xz,
                   s * z + c * xy, 1.0 + c * (-xx - zz), -s * x + c * yz,
                   -s * y + c * xz, s * x + c * yz, 1.0 + c * (-xx - yy)};
    memcpy(d, r, sizeof r);
}

/* joint_references(qd_nom, q, x_mod, x_mod_rate, nominal_rows, singular_tol, lower, upper):
 * robotics.forcectl.joint_references_floats once it has nominal_rows (q_nom is not needed
 * after them) and found x_mod or x_mod_rate not all zero: (q_ref, qd_ref) as two lists, or None when Python's
 * code has to answer (and also when the Jacobian's structural bound does not pass
 * singular_tol: the SVD and the error are Python's). */
static PyObject *joint_references(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double qd_nom[6], q[6], x[6], r[6], nr[12], lo[6], hi[6], tol;
    int limited;
    if (!check_configured())
        return NULL;
    if (nargs != 8 || !finite_seq(args[0], 6, qd_nom) || !finite_seq(args[1], 6, q) ||
        !finite_seq(args[2], 6, x) || !finite_seq(args[3], 6, r) ||
        !finite_seq(args[4], 12, nr) || !finite_args(args + 5, 1, &tol) ||
        !limits_of(args[6], args[7], lo, hi, &limited))
        Py_RETURN_NONE;
    double n11 = nr[0], n12 = nr[1], n13 = nr[2], px = nr[3], n21 = nr[4], n22 = nr[5];
    double n23 = nr[6], py = nr[7], n31 = nr[8], n32 = nr[9], n33 = nr[10], pz = nr[11];
    double d[9];
    rows_from_rotvec(-x[3], -x[4], -x[5], d);
    double d11 = d[0], d12 = d[1], d13 = d[2], d21 = d[3], d22 = d[4], d23 = d[5];
    double d31 = d[6], d32 = d[7], d33 = d[8];
    /* The target pose in _nearest's order: rotation row-major, then position. */
    double pose[12] = {n11 * d11 + n12 * d21 + n13 * d31, n11 * d12 + n12 * d22 + n13 * d32,
                       n11 * d13 + n12 * d23 + n13 * d33,
                       n21 * d11 + n22 * d21 + n23 * d31, n21 * d12 + n22 * d22 + n23 * d32,
                       n21 * d13 + n22 * d23 + n23 * d33,
                       n31 * d11 + n32 * d21 + n33 * d31, n31 * d12 + n32 * d22 + n33 * d32,
                       n31 * d13 + n32 * d23 + n33 * d33,
                       px - (n11 * x[0] + n12 * x[1] + n13 * x[2]),
                       py - (n21 * x[0] + n22 * x[1] + n23 * x[2]),
                       pz - (n31 * x[0] + n32 * x[1] + n33 * x[2])};
    double q_ref[6], rates[6], qd_ref[6];
    /* A pose or a solution that overflowed (or NaN rows of an angle that did): Python's
     * code answers (math raises on them). */
    for (int j = 0; j < 12; j++)
        if (!isfinite(pose[j]))
            Py_RETURN_NONE;
    int found = nearest_core(pose, q, limited ? lo : NULL, limited ? hi : NULL, q_ref);
    if (found < 0)
        return NULL;
    if (found == 0)
        Py_RETURN_NONE;
    for (int j = 0; j < 6; j++)
        if (!isfinite(q_ref[j]))
            Py_RETURN_NONE;
    double twist[6] = {-(n11 * r[0] + n12 * r[1] + n13 * r[2]),
                       -(n21 * r[0] + n22 * r[1] + n23 * r[2]),
                       -(n31 * r[0] + n32 * r[1] + n33 * r[2]),
                       -(n11 * r[3] + n12 * r[4] + n13 * r[5]),
                       -(n21 * r[3] + n22 * r[4] + n23 * r[5]),
                       -(n31 * r[3] + n32 * r[4] + n33 * r[5])};
    double sigma_lower = joint_rates_core(q_ref, twist, rates);
    if (!(sigma_lower >= tol))
        Py_RETURN_NONE;
    for (int j = 0; j < 6; j++)
        qd_ref[j] = qd_nom[j] + rates[j];
    return two_lists(q_ref, 6, qd_ref, 6);
}

static int get_constant(PyObject *dict, const char *name, double *out)
{
    PyObject *v = PyDict_GetItemString(dict, name); /* borrowed */
    if (v == NULL) {
        PyErr_Format(PyExc_KeyError, "robotics._kernels: constant %s missing", name);
        return 0;
    }
    *out = PyFloat_AsDouble(v);
    return !PyErr_Occurred();
}

/* configure_irb2000(constants, hypot): the constants of irb2000.py by name, and math.hypot. */
static PyObject *configure_irb2000(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[] = {"A2", "A3", "D1", "D4", "TOOL_ROT", "WCP_TO_TCP", "A2_SQ",
                                  "L3", "L3_SQ", "TWO_A2_L3", "BETA3", "HALF_PI", "PI",
                                  "TWO_PI", "CT", "ST", "ARM_SINGULAR_TOL",
                                  "WRIST_SINGULAR_TOL", "LIMIT_SLACK", "SIGMA_MIN_SHIFT"};
    double *slots[] = {&A2, &A3, &D1, &D4, &TOOL_ROT, &WCP_TO_TCP, &A2_SQ, &L3, &L3_SQ,
                       &TWO_A2_L3, &BETA3, &HALF_PI, &PI_, &TWO_PI, &CT, &ST, &ARM_TOL,
                       &WRIST_TOL, &LIMIT_SLACK, &SIGMA_SHIFT};
    enum { N = sizeof names / sizeof names[0] };
    double values[N];
    if (nargs != 2 || !PyDict_Check(args[0]) || !PyCallable_Check(args[1])) {
        PyErr_SetString(PyExc_TypeError, "configure_irb2000(constants: dict, hypot)");
        return NULL;
    }
    for (size_t i = 0; i < N; i++) /* all read before any is changed */
        if (!get_constant(args[0], names[i], &values[i]))
            return NULL;
    for (size_t i = 0; i < N; i++)
        *slots[i] = values[i];
    Py_XSETREF(py_hypot, Py_NewRef(args[1]));
    configured = 1;
    Py_RETURN_NONE;
}

/* ---------------------------------------------------------------- robotics/irb6.py */

static double I6_L1, I6_L3, I6_L4, I6_BASE_HEIGHT, I6_J23, I6_LOWER[5], I6_UPPER[5];
static int irb6_configured;

/* configure_irb6(constants): L1, L3, L4, BASE_HEIGHT, J23_LIMIT, LOWER, UPPER (5 each). */
static PyObject *configure_irb6(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const char *names[] = {"L1", "L3", "L4", "BASE_HEIGHT", "J23_LIMIT"};
    double *slots[] = {&I6_L1, &I6_L3, &I6_L4, &I6_BASE_HEIGHT, &I6_J23};
    enum { N = sizeof names / sizeof names[0] };
    double values[N], lower[5], upper[5];
    if (nargs != 1 || !PyDict_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "configure_irb6(constants: dict)");
        return NULL;
    }
    for (size_t i = 0; i < N; i++) /* all read before any is changed */
        if (!get_constant(args[0], names[i], &values[i]))
            return NULL;
    PyObject *lo = PyDict_GetItemString(args[0], "LOWER"), *hi = PyDict_GetItemString(args[0], "UPPER");
    if (lo == NULL || hi == NULL || !float_seq(lo, 5, lower) || !float_seq(hi, 5, upper)) {
        PyErr_SetString(PyExc_ValueError, "configure_irb6: LOWER and UPPER must be 5 floats each");
        return NULL;
    }
    for (size_t i = 0; i < N; i++)
        *slots[i] = values[i];
    memcpy(I6_LOWER, lower, sizeof lower);
    memcpy(I6_UPPER, upper, sizeof upper);
    irb6_configured = 1;
    Py_RETURN_NONE;
}

/* irb6_rows(q, xi, check): fk_rows's 12 floats for q a list of 5 finite floats and
 * xi = FLANGE + tool_length; None when Python's code has to answer (another q, or a joint
 * outside the limits of _check_limits when check is true: it raises). */
static PyObject *irb6_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double q[5], xi;
    if (!irb6_configured) {
        PyErr_SetString(PyExc_RuntimeError, "robotics._kernels: configure_irb6() not called");
        return NULL;
    }
    if (nargs != 3 || !PyList_CheckExact(args[0]) || !finite_seq(args[0], 5, q) ||
        !finite_args(args + 1, 1, &xi))
        Py_RETURN_NONE;
    int check = PyObject_IsTrue(args[2]);
    if (check < 0)
        return NULL;
    if (check) {
        for (int i = 0; i < 5; i++)
            if (!(I6_LOWER[i] <= q[i] && q[i] <= I6_UPPER[i]))
                Py_RETURN_NONE;
        double d23 = q[1] - q[2];
        if (!(-I6_J23 <= d23 && d23 <= I6_J23))
            Py_RETURN_NONE;
    }
    double radial = I6_L3 * sin(q[1]) + I6_L4 * cos(q[2]) + xi * cos(q[3]);
    double z = I6_BASE_HEIGHT + I6_L1 + I6_L3 * cos(q[1]) - I6_L4 * sin(q[2]) - xi * sin(q[3]);
    /* _orientation_rows(q1, q4, q5) */
    double c1 = cos(q[0]), s1 = sin(q[0]), c4 = cos(q[3]), s4 = sin(q[3]);
    double c5 = cos(q[4]), s5 = sin(q[4]);
    double c11 = c4, c12 = s4 * s5, c13 = s4 * c5;
    double c22 = c5, c23 = -s5;
    double c31 = -s4, c32 = c4 * s5, c33 = c4 * c5;
    double rows[12] = {c1 * c11, c1 * c12 - s1 * c22, c1 * c13 - s1 * c23, cos(q[0]) * radial,
                       s1 * c11, s1 * c12 + c1 * c22, s1 * c13 + c1 * c23, sin(q[0]) * radial,
                       c31, c32, c33, z};
    return float_tuple(rows, 12);
}

/* -------------------------------------------------------------- robotics/frames.py */

/* quat_from_rows of 9 floats into q[4]. No branch divides by zero: each takes its radicand
 * from the largest of tr, r11, r22, r33, which makes it at least 1 (so s >= 2 and the
 * norm >= 0.5) for any finite rows. */
static void quat_core(const double r[9], double q[4])
{
    double r11 = r[0], r12 = r[1], r13 = r[2], r21 = r[3], r22 = r[4], r23 = r[5];
    double r31 = r[6], r32 = r[7], r33 = r[8];
    double tr = r11 + r22 + r33, s, a;
    if (tr >= r11 && tr >= r22 && tr >= r33) {
        a = 1.0 + tr;
        s = 2.0 * sqrt(0.0 > a ? 0.0 : a);
        q[0] = 0.25 * s; q[1] = (r32 - r23) / s; q[2] = (r13 - r31) / s; q[3] = (r21 - r12) / s;
    } else if (r11 >= r22 && r11 >= r33) {
        a = 1.0 + r11 - r22 - r33;
        s = 2.0 * sqrt(0.0 > a ? 0.0 : a);
        q[0] = (r32 - r23) / s; q[1] = 0.25 * s; q[2] = (r12 + r21) / s; q[3] = (r13 + r31) / s;
    } else if (r22 >= r33) {
        a = 1.0 + r22 - r11 - r33;
        s = 2.0 * sqrt(0.0 > a ? 0.0 : a);
        q[0] = (r13 - r31) / s; q[1] = (r12 + r21) / s; q[2] = 0.25 * s; q[3] = (r23 + r32) / s;
    } else {
        a = 1.0 + r33 - r11 - r22;
        s = 2.0 * sqrt(0.0 > a ? 0.0 : a);
        q[0] = (r21 - r12) / s; q[1] = (r13 + r31) / s; q[2] = (r23 + r32) / s; q[3] = 0.25 * s;
    }
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int i = 0; i < 4; i++)
        q[i] = q[i] / n;
    if (q[0] < 0.0)
        for (int i = 0; i < 4; i++)
            q[i] = -q[i];
}

/* quat_from_rows(rot): the (w, x, y, z) of 9 finite floats, or None. */
static PyObject *quat_from_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double r[9], q[4];
    if (nargs != 1 || !finite_seq(args[0], 9, r))
        Py_RETURN_NONE;
    quat_core(r, q);
    return float_tuple(q, 4);
}

/* rows_from_quat of v[4] into r[9]; 0 for a quaternion of zero norm. */
static int rows_core(const double v[4], double r[9])
{
    double w = v[0], x = v[1], y = v[2], z = v[3];
    double n = sqrt(w * w + x * x + y * y + z * z);
    if (!(n > 1e-12))
        return 0;
    w = w / n; x = x / n; y = y / n; z = z / n;
    double m[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                   2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                   2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)};
    memcpy(r, m, sizeof m);
    return 1;
}

/* rows_from_quat(q): the 9 rows of 4 finite floats, or None (another q, or a quaternion of
 * zero norm: Python's RoboticsError). */
static PyObject *rows_from_quat(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double v[4], r[9];
    if (nargs != 1 || !finite_seq(args[0], 4, v) || !rows_core(v, r))
        Py_RETURN_NONE;
    return float_tuple(r, 9);
}

/* -------------------------------------------------------------- robotics/wrench.py */

/* beam_displacement(p6, quat6, p2000, quat2000, base_p, base_yaw, beam_length, grasp):
 * (dX, tcp_rotation) of beam_displacement_floats, or None (a value that is not a finite
 * float, a quaternion of zero norm). */
static PyObject *beam_displacement(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double p6[3], q6[4], p2[3], q2[4], bp[3], yl[2], g[9], a[9], t[9];
    if (nargs != 8 || !finite_seq(args[0], 3, p6) || !finite_seq(args[1], 4, q6) ||
        !finite_seq(args[2], 3, p2) || !finite_seq(args[3], 4, q2) ||
        !finite_seq(args[4], 3, bp) || !finite_args(args + 5, 2, yl) ||
        !finite_seq(args[7], 9, g) || !rows_core(q6, a) || !rows_core(q2, t))
        Py_RETURN_NONE;
    double a11 = a[0], a12 = a[1], a13 = a[2], a21 = a[3], a22 = a[4], a23 = a[5];
    double a31 = a[6], a32 = a[7], a33 = a[8];
    double g11 = g[0], g12 = g[1], g13 = g[2], g21 = g[3], g22 = g[4], g23 = g[5];
    double g31 = g[6], g32 = g[7], g33 = g[8];
    double length = yl[1];
    double e11 = a11 * g11 + a12 * g21 + a13 * g31, e12 = a11 * g12 + a12 * g22 + a13 * g32;
    double e13 = a11 * g13 + a12 * g23 + a13 * g33;
    double e21 = a21 * g11 + a22 * g21 + a23 * g31, e22 = a21 * g12 + a22 * g22 + a23 * g32;
    double e23 = a21 * g13 + a22 * g23 + a23 * g33;
    double e31 = a31 * g11 + a32 * g21 + a33 * g31, e32 = a31 * g12 + a32 * g22 + a33 * g32;
    double e33 = a31 * g13 + a32 * g23 + a33 * g33;
    double ex = p6[0] + length * a11, ey = p6[1] + length * a21, ez = p6[2] + length * a31;
    double c = cos(yl[0]), sn = sin(yl[0]);
    double dx = ex - bp[0], dy = ey - bp[1], dz = ez - bp[2];
    /* The beam end in the IRB 2000 base frame, and contact_displacement_floats against the
     * TCP (t, p2) there. */
    double b11 = c * e11 + sn * e21, b12 = c * e12 + sn * e22, b13 = c * e13 + sn * e23;
    double bx = c * dx + sn * dy;
    double b21 = -sn * e11 + c * e21, b22 = -sn * e12 + c * e22, b23 = -sn * e13 + c * e23;
    double by = -sn * dx + c * dy;
    double b31 = e31, b32 = e32, b33 = e33, bz = dz;
    double t11 = t[0], t12 = t[1], t13 = t[2], t21 = t[3], t22 = t[4], t23 = t[5];
    double t31 = t[6], t32 = t[7], t33 = t[8];
    double ux = bx - p2[0], uy = by - p2[1], uz = bz - p2[2];
    double rel[9] = {t11 * b11 + t21 * b21 + t31 * b31, t11 * b12 + t21 * b22 + t31 * b32,
                     t11 * b13 + t21 * b23 + t31 * b33, t12 * b11 + t22 * b21 + t32 * b31,
                     t12 * b12 + t22 * b22 + t32 * b32, t12 * b13 + t22 * b23 + t32 * b33,
                     t13 * b11 + t23 * b21 + t33 * b31, t13 * b12 + t23 * b22 + t33 * b32,
                     t13 * b13 + t23 * b23 + t33 * b33};
    double dX[6] = {t11 * ux + t21 * uy + t31 * uz, t12 * ux + t22 * uy + t32 * uz,
                    t13 * ux + t23 * uy + t33 * uz, 0.0, 0.0, 0.0};
    /* rotvec_from_rows(rel) of robotics/frames.py */
    double q[4];
    quat_core(rel, q);
    double w = q[0], x = q[1], y = q[2], z = q[3];
    double sv = sqrt(x * x + y * y + z * z);
    if (sv < 1e-15) {
        dX[3] = 2.0 * x; dX[4] = 2.0 * y; dX[5] = 2.0 * z;
    } else {
        double f = 2.0 * atan2(sv, w) / sv;
        dX[3] = x * f; dX[4] = y * f; dX[5] = z * f;
    }
    PyObject *d = float_list(dX, 6), *r = NULL, *out = NULL;
    if (d != NULL && (r = float_tuple(t, 9)) != NULL)
        out = PyTuple_Pack(2, d, r);
    Py_XDECREF(d);
    Py_XDECREF(r);
    return out;
}

/* --------------------------------------------------------------- robotics/plant.py */

#define MAX_JOINTS 16

/* A list or tuple of exact floats (any values) and its length, at most MAX_JOINTS; -1
 * otherwise. */
static Py_ssize_t floats_any(PyObject *seq, double *out)
{
    if (!(PyList_CheckExact(seq) || PyTuple_CheckExact(seq)))
        return -1;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(seq);
    if (n > MAX_JOINTS || !float_seq(seq, n, out))
        return -1;
    return n;
}

/* first_order_step(q, q_ref, qd_ref, T, factors): (q_next, qd_next), or None (sequences
 * of different lengths or not of floats: Python's zip(strict=True) raises or converts). */
static PyObject *first_order_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double q[MAX_JOINTS], r[MAX_JOINTS], v[MAX_JOINTS], t[MAX_JOINTS], a[MAX_JOINTS];
    double q1[MAX_JOINTS], qd1[MAX_JOINTS];
    if (nargs != 5)
        Py_RETURN_NONE;
    Py_ssize_t n = floats_any(args[0], q);
    if (n < 0 || floats_any(args[1], r) != n || floats_any(args[2], v) != n ||
        floats_any(args[3], t) != n || floats_any(args[4], a) != n)
        Py_RETURN_NONE;
    for (Py_ssize_t i = 0; i < n; i++) {
        if (t[i] == 0.0) /* Python's ZeroDivisionError */
            Py_RETURN_NONE;
        double x_ss = r[i] + t[i] * v[i];
        q1[i] = q[i] + (x_ss - q[i]) * a[i];
        qd1[i] = v[i] + (r[i] - q1[i]) / t[i];
    }
    return two_lists(q1, n, qd1, n);
}

/* saturate(q, qd, lower, upper): (q_sat, qd_sat, at_stop), or None. */
static PyObject *saturate(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    double q[MAX_JOINTS], v[MAX_JOINTS], lo[MAX_JOINTS], hi[MAX_JOINTS];
    double qs[MAX_JOINTS], vs[MAX_JOINTS];
    int stop[MAX_JOINTS];
    if (nargs != 4)
        Py_RETURN_NONE;
    Py_ssize_t n = floats_any(args[0], q);
    if (n < 0 || floats_any(args[1], v) != n || floats_any(args[2], lo) != n ||
        floats_any(args[3], hi) != n)
        Py_RETURN_NONE;
    for (Py_ssize_t i = 0; i < n; i++) {
        int below = q[i] < lo[i], above = q[i] > hi[i];
        qs[i] = below ? lo[i] : above ? hi[i] : q[i];
        vs[i] = (below && v[i] < 0.0) || (above && v[i] > 0.0) ? 0.0 : v[i];
        stop[i] = below || above;
    }
    PyObject *x = float_list(qs, n), *y = float_list(vs, n), *z = PyList_New(n), *out = NULL;
    if (x != NULL && y != NULL && z != NULL) {
        for (Py_ssize_t i = 0; i < n; i++)
            PyList_SET_ITEM(z, i, Py_NewRef(stop[i] ? Py_True : Py_False));
        out = PyTuple_Pack(3, x, y, z);
    }
    Py_XDECREF(x);
    Py_XDECREF(y);
    Py_XDECREF(z);
    return out;
}

#define METHOD(name, doc) {#name, (PyCFunction)(void (*)(void))name, METH_FASTCALL, doc}

static PyMethodDef methods[] = {
    METHOD(configure_irb2000,
           "configure_irb2000(constants, hypot): the constants of robotics.irb2000, math.hypot."),
    METHOD(configure_irb6, "configure_irb6(constants): the constants of robotics.irb6."),
    METHOD(irb6_rows, "irb6_rows(q, xi, check): robotics.irb6.fk_rows with "
                      "xi = FLANGE + tool_length, or None."),
    METHOD(quat_from_rows, "quat_from_rows(rot): robotics.frames.quat_from_rows, or None."),
    METHOD(rows_from_quat, "rows_from_quat(q): robotics.frames.rows_from_quat, or None."),
    METHOD(beam_displacement, "beam_displacement(p6, quat6, p2000, quat2000, base_p, base_yaw, "
                              "beam_length, grasp): robotics.wrench.beam_displacement_floats, "
                              "or None."),
    METHOD(first_order_step, "first_order_step(q, q_ref, qd_ref, T, factors): "
                             "robotics.plant.first_order_step_floats, or None."),
    METHOD(saturate, "saturate(q, qd, lower, upper): robotics.plant.saturate_floats, or None."),
    METHOD(rows_at, "rows_at(q1, ..., q6, offset): robotics.irb2000._rows_at, or None."),
    METHOD(joint_rates, "joint_rates(q1, ..., q6, vx, vy, vz, ox, oy, oz): "
                        "robotics.irb2000.joint_rates, or None."),
    METHOD(nearest, "nearest(pose, near, lower, upper): robotics.irb2000._nearest, or None."),
    METHOD(joint_references, "joint_references(qd_nom, q, x_mod, x_mod_rate, nominal_rows, "
                             "singular_tol, lower, upper): "
                             "robotics.forcectl.joint_references_floats, or None."),
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_kernels",
    "The FMUs' per-step kernels of robotics in C (the same bits; see robotics.compiled).", -1,
    methods,
};

PyMODINIT_FUNC PyInit__kernels(void)
{
    PyObject *m = PyModule_Create(&module);
    if (m != NULL && PyModule_AddIntConstant(m, "VERSION", VERSION) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
