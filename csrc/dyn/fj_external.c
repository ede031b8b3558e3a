/* Arm kind FJ_ARM_EXTERNAL: the link side belongs to another model (a co-simulation host's multibody model, through
 * the FMU of docs/fmi.md "Drive mode"; or a prescribed link motion).
 *
 * The arm has no dynamics of its own: over an fj_step call the link accelerations are held at the caller's values,
 *   q_ddot_i = qdd_ext_i                                  (independent of tau, q, q_dot)
 * so that from the state at the call's start q_i(t) = q_i + q_dot_i (t - t0) + (1/2) qdd_ext_i (t - t0)^2 exactly
 * (RK4 integrates a quadratic without error). The caller sets q, q_dot in fj_data.x and qdd_ext between calls; the
 * joint torque tau = k (theta - q) + d (theta_dot - q_dot) the motors apply is the output it feeds to its model.
 * No inertia, no gravity: M, C q_dot, G are zero and so is the potential. Link friction belongs to the host's model,
 * so its coefficients k_v, k_c must be zero (the energy rows would otherwise count a friction loss no body sees). */
#include "fj_dyn_impl.h"

static fj_status check(const fj_arm *a, fj_error *err) {
    char f[32];
    for (int i = 0; i < a->n; ++i) {
        if (!isfinite(a->qdd_ext[i])) {
            snprintf(f, sizeof f, "arm.qdd_ext[%d]", i);
            return fj_err_set(err, f, "finite", a->qdd_ext[i]);
        }
        if (a->k_v[i] != 0.0 || a->k_c[i] != 0.0) {
            snprintf(f, sizeof f, a->k_v[i] != 0.0 ? "arm.k_v[%d]" : "arm.k_c[%d]", i);
            return fj_err_set(err, f, "0: link friction is in the host's model",
                              a->k_v[i] != 0.0 ? a->k_v[i] : a->k_c[i]);
        }
    }
    return FJ_OK;
}

static void terms(const fj_arm *a, const double *q, const double *qd, double *M, double *Cqd, double *G) {
    (void)q;
    (void)qd;
    const int n = a->n;
    for (int i = 0; i < n * n; ++i) M[i] = 0.0;
    for (int i = 0; i < n; ++i) Cqd[i] = G[i] = 0.0;
}

static void forward(const fj_arm *a, const double *q, const double *qd, const double *tau, const double *F,
                    double *qdd) {
    (void)q;
    (void)qd;
    (void)tau;
    (void)F;
    for (int i = 0; i < a->n; ++i) qdd[i] = a->qdd_ext[i];
}

static double potential(const fj_arm *a, const double *q) {
    (void)a;
    (void)q;
    return 0.0;
}

/* no inverse dynamics: the links are the host model's (fj_arm_inverse answers FJ_EKIND, an outer loop is refused) */
const fj_arm_def fj_arm_external = {"external", check, terms, forward, potential, NULL, NULL};
