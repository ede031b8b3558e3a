/* Arm kind FJ_ARM_SERIAL: a kinematic chain of n revolute joints with arbitrary axes (docs/serial.md): the
 * parameter check, the derived fields, the arm table entry and the one dispatch of the forward dynamics. The
 * algorithms are one file each: fj_serial_rnea.c (RNEA, CRBA, CRBA + Cholesky), fj_serial_aba.c (the ABA);
 * conventions in fj_serial_impl.h. */
#include "fj_serial_impl.h"

/* ------------------------------------------------------------------ the table entry */
static fj_status bad(fj_error *err, const char *what, int i, const char *range, double v) {
    char f[32];
    snprintf(f, sizeof f, "arm.%.12s[%d]", what, i);
    return fj_err_set(err, f, range, v);
}

static fj_status check(const fj_arm *a, fj_error *err) {
    if (a->algo != FJ_SERIAL_ABA && a->algo != FJ_SERIAL_CRBA)
        return fj_err_set(err, "arm.algo", "0 (ABA) or 1 (CRBA)", a->algo);
    for (int k = 0; k < 3; ++k)
        if (!isfinite(a->gravity[k])) return bad(err, "gravity", k, "finite", a->gravity[k]);
    for (int i = 0; i < a->n; ++i) {
        for (int k = 0; k < 9; ++k)
            if (!isfinite(a->R0[i][k])) return bad(err, "R0", i, "finite", a->R0[i][k]);
        /* R0 orthonormal with det +1 */
        const v3 c0 = mk(a->R0[i][0], a->R0[i][3], a->R0[i][6]), c1 = mk(a->R0[i][1], a->R0[i][4], a->R0[i][7]),
                 c2 = mk(a->R0[i][2], a->R0[i][5], a->R0[i][8]);
        const double orth = fabs(dot(c0, c0) - 1) + fabs(dot(c1, c1) - 1) + fabs(dot(c2, c2) - 1) +
                            fabs(dot(c0, c1)) + fabs(dot(c0, c2)) + fabs(dot(c1, c2)) +
                            fabs(dot(cross(c0, c1), c2) - 1);
        if (!(orth < 1e-9)) return bad(err, "R0", i, "a rotation matrix (orthonormal, det +1)", orth);
        for (int k = 0; k < 3; ++k) {
            if (!isfinite(a->p0[i][k])) return bad(err, "p0", i, "finite", a->p0[i][k]);
            if (!isfinite(a->com[i][k])) return bad(err, "com", i, "finite", a->com[i][k]);
        }
        const v3 ax = ld(a->axis[i]);
        if (!(fabs(dot(ax, ax) - 1.0) < 1e-12)) return bad(err, "axis", i, "a unit vector", sqrt(dot(ax, ax)));
        if (!(a->mass[i] > 0.0 && isfinite(a->mass[i]))) return bad(err, "mass", i, "a finite number > 0", a->mass[i]);
        const double *I = a->inertia[i];
        for (int k = 0; k < 6; ++k)
            if (!isfinite(I[k])) return bad(err, "inertia", i, "finite", I[k]);
        /* positive definite (Sylvester) and the triangle inequalities of principal moments */
        const double d1 = I[0], d2 = I[0] * I[3] - I[1] * I[1];
        const double d3 = I[0] * (I[3] * I[5] - I[4] * I[4]) - I[1] * (I[1] * I[5] - I[4] * I[2]) +
                          I[2] * (I[1] * I[4] - I[3] * I[2]);
        if (!(d1 > 0.0 && d2 > 0.0 && d3 > 0.0))
            return bad(err, "inertia", i, "positive definite", d3 <= 0.0 ? d3 : d2 <= 0.0 ? d2 : d1);
    }
    return FJ_OK;
}

/* derived: first moments, inertias about the body origins Io = Ic + m (|c|^2 1 - c c^T), the z-axis flags */
static void prepare(fj_arm *a) {
    a->allz_ = 1;
    for (int i = 0; i < a->n; ++i) {
        const double m = a->mass[i];
        const double *c = a->com[i], *I = a->inertia[i];
        const double cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        for (int k = 0; k < 3; ++k) a->mc_[i][k] = m * c[k];
        a->Io_[i][0] = I[0] + m * (cc - c[0] * c[0]);
        a->Io_[i][1] = I[1] - m * c[0] * c[1];
        a->Io_[i][2] = I[2] - m * c[0] * c[2];
        a->Io_[i][3] = I[3] + m * (cc - c[1] * c[1]);
        a->Io_[i][4] = I[4] - m * c[1] * c[2];
        a->Io_[i][5] = I[5] + m * (cc - c[2] * c[2]);
        a->zaxis_[i] = a->axis[i][0] == 0.0 && a->axis[i][1] == 0.0 && a->axis[i][2] == 1.0;
        a->allz_ &= a->zaxis_[i];
        /* R0 a signed permutation, exactly: one entry +-1 per row, the others 0 */
        int fast = 1;
        for (int r = 0; r < 3 && fast; ++r) {
            int ones = 0;
            for (int k = 0; k < 3; ++k) {
                const double v = a->R0[i][3 * r + k];
                if (v == 1.0 || v == -1.0) {
                    ++ones;
                    a->perm_[i][r] = k;
                    a->sg_[i][r] = v;
                } else if (v != 0.0) {
                    fast = 0;
                }
            }
            if (ones != 1) fast = 0;
        }
        a->fastR_[i] = fast && a->zaxis_[i];
        const int *pm = a->perm_[i];
        const double *sg = a->sg_[i];
        const int p021 = a->fastR_[i] && pm[0] == 0 && pm[1] == 2 && pm[2] == 1 && sg[0] == 1.0;
        a->rcode_[i] = !a->fastR_[i] ? 0
                       : (pm[0] == 0 && pm[1] == 1 && pm[2] == 2 && sg[0] == 1.0 && sg[1] == 1.0 && sg[2] == 1.0) ? 1
                       : (p021 && sg[1] == -1.0 && sg[2] == 1.0) ? 2
                       : (p021 && sg[1] == 1.0 && sg[2] == -1.0) ? 3 : 0;
    }
    a->ready = FJ_SERIAL_READY;
}

static void terms(const fj_arm *a, const double *q, const double *qd, double *M, double *Cqd, double *G) {
    m3 E[N];
    fj_serial_crba(a, q, M, E);
    double zero[N] = {0};
    fj_serial_rnea(a, q, zero, NULL, 1, G);
    fj_serial_rnea(a, q, qd, NULL, 0, Cqd);
}

static void forward(const fj_arm *a, const double *q, const double *qd, const double *tau, const double *F,
                    double *qdd) {
    fj_serial_forward_cs(a, q, NULL, NULL, qd, tau, F, qdd);
}

/* V = -sum_i m_i g . (p_i + R_i c_i), the bodies' poses in the base frame by forward kinematics */
static double potential(const fj_arm *a, const double *q) {
    double Rw[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    v3 pw = mk(0, 0, 0);
    const v3 g = ld(a->gravity);
    double V = 0.0;
    for (int i = 0; i < a->n; ++i) {
        m3 E;
        joint_E(a, i, q[i], &E);
        const m3 W = {{Rw[0], Rw[1], Rw[2], Rw[3], Rw[4], Rw[5], Rw[6], Rw[7], Rw[8]}};
        pw = add(pw, mv(&W, ld(a->p0[i])));
        /* R_w,i = R_w,p E^T */
        double Rn[9];
        for (int r = 0; r < 3; ++r)
            for (int k = 0; k < 3; ++k)
                Rn[3 * r + k] = Rw[3 * r] * E.m[3 * k] + Rw[3 * r + 1] * E.m[3 * k + 1] + Rw[3 * r + 2] * E.m[3 * k + 2];
        for (int k = 0; k < 9; ++k) Rw[k] = Rn[k];
        const m3 Wn = {{Rw[0], Rw[1], Rw[2], Rw[3], Rw[4], Rw[5], Rw[6], Rw[7], Rw[8]}};
        const v3 cw = add(pw, mv(&Wn, ld(a->com[i])));
        V -= a->mass[i] * dot(g, cw);
    }
    return V;
}

/* the RNEA (fj_serial_rnea.c) */
static void inverse(const fj_arm *a, const double *q, const double *qd, const double *qdd, int grav, double *tau) {
    fj_serial_rnea(a, q, qd, qdd, grav, tau);
}

const fj_arm_def fj_arm_serial = {"serial", check, terms, forward, potential, prepare, inverse};

/* Bench hook (bench/bench_serial.py declares it): n_calls forward dynamics by algorithm algo (2: the general ABA
 * even if every axis is z), cycling through n_states states (q, qd, tau rows of n values each, in qs), the results
 * summed into *sink (so nothing is optimised away). One C call for many evaluations: the caller's call overhead is
 * amortised. */
void fj_serial_bench(const fj_arm *a, int algo, const double *qs, int64_t n_states, int64_t n_calls, double *sink);
void fj_serial_bench(const fj_arm *a, int algo, const double *qs, int64_t n_states, int64_t n_calls, double *sink) {
    const int n = a->n;
    double qdd[N], F[N] = {0}, s = 0.0;
    for (int64_t c = 0; c < n_calls; ++c) {
        const double *r = qs + (c % n_states) * 3 * n;
        if (algo == FJ_SERIAL_CRBA) fj_serial_crba_forward(a, r, r + n, r + 2 * n, F, qdd);
        else if (a->allz_ && algo != 2) fj_serial_aba_z(a, r, NULL, NULL, r + n, r + 2 * n, F, qdd);
        else fj_serial_aba(a, r, NULL, NULL, r + n, r + 2 * n, F, qdd);
        s += qdd[n - 1];
    }
    *sink = s;
}
