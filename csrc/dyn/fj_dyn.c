/* The arm table and the public arm functions, which dispatch on the kind. */
#include "fj_dyn_impl.h"

/* one entry per fj_arm_kind, in enum order */
const fj_arm_def *const fj_arm_table[] = {&fj_arm_planar2, &fj_arm_serial, &fj_arm_external};
const int fj_arm_table_size = (int)(sizeof fj_arm_table / sizeof fj_arm_table[0]);

fj_status fj_arm_check(const fj_arm *a, fj_error *err) {
    const fj_arm_def *def = fj_arm_def_of(a->kind);
    if (!def) {
        fj_err_set(err, "arm.kind", NULL, a->kind);
        return FJ_EKIND;
    }
    if (a->n < 1 || a->n > FJ_MAX_JOINTS) return fj_err_set(err, "arm.n", "1 .. FJ_MAX_JOINTS", a->n);
    if (!(a->eps_c > 0.0 && isfinite(a->eps_c))) return fj_err_set(err, "arm.eps_c", "a finite number > 0", a->eps_c);
    for (int i = 0; i < a->n; ++i) {
        char f[32];
        if (!(a->k_v[i] >= 0.0 && isfinite(a->k_v[i]))) {
            snprintf(f, sizeof f, "arm.k_v[%d]", i);
            return fj_err_set(err, f, "a finite number >= 0", a->k_v[i]);
        }
        if (!(a->k_c[i] >= 0.0 && isfinite(a->k_c[i]))) {
            snprintf(f, sizeof f, "arm.k_c[%d]", i);
            return fj_err_set(err, f, "a finite number >= 0", a->k_c[i]);
        }
    }
    return def->check(a, err);
}

fj_status fj_arm_init(fj_arm *a, fj_error *err) {
    const fj_status st = fj_arm_check(a, err);
    if (st != FJ_OK) return st;
    const fj_arm_def *def = fj_arm_def_of(a->kind);
    if (def->prepare) def->prepare(a);
    return FJ_OK;
}

/* the arm's entry if it may be evaluated (a serial arm must have been through fj_arm_init) */
static const fj_arm_def *usable(const fj_arm *a) {
    const fj_arm_def *def = fj_arm_def_of(a->kind);
    if (!def || a->n < 1 || a->n > FJ_MAX_JOINTS) return NULL;
    if (def->prepare && a->ready != FJ_SERIAL_READY) return NULL;
    return def;
}

static void friction(const fj_arm *a, const double *qd, double *F) {
    const double inv_eps = 1.0 / a->eps_c;
    for (int i = 0; i < a->n; ++i) F[i] = fj_friction(a, i, qd[i], fj_tanh_sat(qd[i] * inv_eps));
}

fj_status fj_arm_terms(const fj_arm *a, const double *q, const double *qd, double *M, double *Cqd, double *G,
                       double *F) {
    const fj_arm_def *def = usable(a);
    if (!def) return fj_arm_def_of(a->kind) ? FJ_EINIT : FJ_EKIND;
    def->terms(a, q, qd, M, Cqd, G);
    friction(a, qd, F);
    return FJ_OK;
}

double fj_arm_potential(const fj_arm *a, const double *q) {
    const fj_arm_def *def = usable(a);
    return def ? def->potential(a, q) : NAN;
}

fj_status fj_arm_forward(const fj_arm *a, const double *q, const double *qd, const double *tau, double *qdd) {
    const fj_arm_def *def = usable(a);
    if (!def) return fj_arm_def_of(a->kind) ? FJ_EINIT : FJ_EKIND;
    double F[FJ_MAX_JOINTS];
    friction(a, qd, F);
    def->forward(a, q, qd, tau, F, qdd);
    return FJ_OK;
}

fj_status fj_arm_inverse(const fj_arm *a, const double *q, const double *qd, const double *qdd, int grav,
                         double *tau) {
    const fj_arm_def *def = usable(a);
    if (!def) return fj_arm_def_of(a->kind) ? FJ_EINIT : FJ_EKIND;
    if (!def->inverse) return FJ_EKIND; /* an arm kind without inverse dynamics */
    static const double zero[FJ_MAX_JOINTS] = {0};
    def->inverse(a, q, qd ? qd : zero, qdd ? qdd : zero, grav, tau);
    return FJ_OK;
}
