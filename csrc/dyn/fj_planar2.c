/* Arm kind FJ_ARM_PLANAR2: planar two-link arm, point masses at the distal link ends, angles from the horizontal
 * (paper eq. 36). The equations are in fj_planar2_impl.h, shared with the engine's fast path. */
#include "fj_dyn_impl.h"
#include "fj_planar2_impl.h"

static fj_status check(const fj_arm *a, fj_error *err) {
    if (a->n != 2) return fj_err_set(err, "arm.n", "2: the planar two-link arm", a->n);
    const char *pos = "a finite number > 0";
    if (!(a->M1 > 0.0 && isfinite(a->M1))) return fj_err_set(err, "arm.M1", pos, a->M1);
    if (!(a->M2 > 0.0 && isfinite(a->M2))) return fj_err_set(err, "arm.M2", pos, a->M2);
    if (!(a->L1 > 0.0 && isfinite(a->L1))) return fj_err_set(err, "arm.L1", pos, a->L1);
    if (!(a->L2 > 0.0 && isfinite(a->L2))) return fj_err_set(err, "arm.L2", pos, a->L2);
    if (!(a->g >= 0.0 && isfinite(a->g))) return fj_err_set(err, "arm.g", "a finite number >= 0", a->g);
    return FJ_OK;
}

/* the arm's constants and sin/cos of q1, q2: sc = (s1, c1, s2, c2) */
static void prepare(const fj_arm *a, const double *q, fj_planar2_consts *p, double sc[4]) {
    fj_planar2_consts_init(a, p);
    fj_sincos_rr(q[0], &sc[0], &sc[1]);
    fj_sincos_rr(q[1], &sc[2], &sc[3]);
}

static void terms(const fj_arm *a, const double *q, const double *qd, double *M, double *Cqd, double *G) {
    fj_planar2_consts p;
    double sc[4];
    prepare(a, q, &p, sc);
    fj_planar2_terms_cs(&p, sc[0], sc[1], sc[2], sc[3], qd, M, Cqd, G);
}

static void forward(const fj_arm *a, const double *q, const double *qd, const double *tau, const double *F,
                    double *qdd) {
    fj_planar2_consts p;
    double sc[4];
    prepare(a, q, &p, sc);
    fj_planar2_forward_cs(&p, sc[0], sc[1], sc[2], sc[3], qd, tau, F, qdd);
}

/* V = M1 g L1 sin q1 + M2 g (L1 sin q1 + L2 sin(q1+q2)); q = (-pi/2, 0) hangs straight down. */
static double potential(const fj_arm *a, const double *q) {
    return a->g * ((a->M1 + a->M2) * a->L1 * sin(q[0]) + a->M2 * a->L2 * sin(q[0] + q[1]));
}

/* tau = M q_ddot + C q_dot + (grav ? G : 0) from the terms of fj_planar2_impl.h */
static void inverse(const fj_arm *a, const double *q, const double *qd, const double *qdd, int grav, double *tau) {
    double M[4], Cqd[2], G[2];
    terms(a, q, qd, M, Cqd, G);
    tau[0] = (M[0] * qdd[0] + M[1] * qdd[1]) + Cqd[0] + (grav ? G[0] : 0.0);
    tau[1] = (M[2] * qdd[0] + M[3] * qdd[1]) + Cqd[1] + (grav ? G[1] : 0.0);
}

const fj_arm_def fj_arm_planar2 = {"planar2", check, terms, forward, potential, NULL, inverse};
