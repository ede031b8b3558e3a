/* Plant building blocks: validation, the full derivative, energies, the inverter models (docs/model.md §2-5).
 * The equations are in fj_plant_impl.h, shared with the engine's hot path. */
#include "fj_plant_impl.h"
#include <stdio.h>
#include <string.h>

static fj_status joint_range(fj_error *err, const char *name, int j, const char *range, double v) {
    char f[48];
    snprintf(f, sizeof f, "joint[%d].%s", j, name);
    return fj_err_set(err, f, range, v);
}

/* the constants of the derivative (fj_plant_coeffs), derived once per model */
static void coeffs_init(const fj_plant *pl, fj_plant_coeffs *c) {
    const fj_arm *a = &pl->arm;
    memset(c, 0, sizeof *c);
    if (a->kind == FJ_ARM_PLANAR2) fj_planar2_consts_init(a, &c->arm2);
    c->inv_eps_c = 1.0 / a->eps_c;
    c->cs = fj_arm_uses_cs(a);
    for (int i = 0; i < pl->n; ++i) {
        const fj_joint *jp = &pl->joint[i];
        c->k_v[i] = a->k_v[i];
        c->k_c[i] = a->k_c[i];
        c->k[i] = jp->k;
        c->d[i] = jp->d;
        c->damped |= jp->d != 0.0;
        c->inv_J[i] = 1.0 / jp->J;
        c->gkt[i] = jp->gamma * pl->k_t[i];
        c->k_om[i] = jp->k_omega;
        c->R15[i] = 1.5 * jp->R;
        c->inv_L[i] = 1.0 / jp->L;
        c->Pg[i] = jp->P * jp->gamma;
        c->RL[i] = jp->R / jp->L;
        c->lamL[i] = jp->lambda0 / jp->L;
        c->thermal_any |= pl->thermal[i].kind != FJ_THERMAL_NONE;
    }
}

fj_status fj_plant_init(fj_plant *p, fj_error *err) {
    const fj_status st = fj_arm_init(&p->arm, err);
    if (st != FJ_OK) return st;
    if (p->n != p->arm.n) return fj_err_set(err, "n (must equal arm.n)", NULL, p->n);
    static const char *const pos = "a finite number > 0", *const nonneg = "a finite number >= 0";
#define POS_(f) if (!(jp->f > 0.0 && isfinite(jp->f))) return joint_range(err, #f, i, pos, jp->f)
#define NONNEG_(f) if (!(jp->f >= 0.0 && isfinite(jp->f))) return joint_range(err, #f, i, nonneg, jp->f)
    for (int i = 0; i < p->n; ++i) {
        const fj_joint *jp = &p->joint[i];
        POS_(k);
        NONNEG_(d);
        POS_(J);
        POS_(gamma);
        NONNEG_(k_omega);
        NONNEG_(R);
        POS_(L);
        NONNEG_(lambda0);
        POS_(P);
        if (!isfinite(jp->theta_e0)) return joint_range(err, "theta_e0", i, "a finite number", jp->theta_e0);
        const fj_status ts = fj_thermal_check(&p->thermal[i], i, err);
        if (ts != FJ_OK) return ts;
        const double U0 = p->inverter[i].U0;
        if (!(U0 > 0.0 && isfinite(U0))) {
            char f[32];
            snprintf(f, sizeof f, "inverter[%d].U0", i);
            return fj_err_set(err, f, pos, U0);
        }
        p->k_t[i] = 1.5 * jp->P * jp->lambda0; /* k_t = (3/2) P lambda0 */
        p->u_max[i] = (4.0 / 3.0) * U0;        /* |u_dq| of an active switching vector */
    }
#undef POS_
#undef NONNEG_
    coeffs_init(p, &p->c);
    return FJ_OK;
}

void fj_plant_set_ideal(fj_plant *p, int j) {
    fj_plant_coeffs *c = &p->c;
    c->ideal[j] = 1;
    c->ideal_any = 1;
    c->gkt[j] = c->lamL[j] = c->Pg[j] = 0.0;
}

void fj_deriv(const fj_plant *pl, const double *x, const double *u_d, const double *u_q, double *dx) {
    fj_mech_at(pl, x, dx);
    fj_elec_in u;
    fj_elec_in_set(&pl->c, pl->n, u_d, u_q, &u);
    fj_elec_impl(&pl->c, pl->n, x, &u, dx);
}

void fj_energy(const fj_plant *pl, const double *x, double *kinetic, double *spring, double *gravity,
               double *magnetic) {
    const int n = pl->n;
    const double *q = x, *qd = x + n, *th = x + 2 * n, *thd = x + 3 * n, *id = x + 4 * n, *iq = x + 5 * n;
    double M[FJ_MAX_JOINTS * FJ_MAX_JOINTS], Cqd[FJ_MAX_JOINTS], G[FJ_MAX_JOINTS], F[FJ_MAX_JOINTS];
    fj_arm_terms(&pl->arm, q, qd, M, Cqd, G, F);
    double ek = 0.0;
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k) ek += 0.5 * qd[i] * M[i * n + k] * qd[k];
    double es = 0.0, em = 0.0;
    for (int i = 0; i < n; ++i) {
        const fj_joint *jp = &pl->joint[i];
        ek += 0.5 * jp->J * thd[i] * thd[i];
        es += 0.5 * jp->k * (th[i] - q[i]) * (th[i] - q[i]);
        em += 0.75 * jp->L * (id[i] * id[i] + iq[i] * iq[i]); /* (3/2)(L/2)|i_dq|^2 */
    }
    *kinetic = ek;
    *spring = es;
    *gravity = fj_arm_potential(&pl->arm, q);
    *magnetic = em;
}

/* §5: u_d = (2/3) sum_k u_k cos theta_k,  u_q = -(2/3) sum_k u_k sin theta_k  (fjc_park) */
void fj_park(double theta_e, double u1, double u2, double u3, double *u_d, double *u_q) {
    double s, c;
    fj_sincos_rr(theta_e, &s, &c);
    fjc_park(c, s, u1, u2, u3, u_d, u_q);
}

int fj_avg_inverter(double theta_e, double U0, double *u_d, double *u_q) {
    double s, c;
    fj_sincos(theta_e, &s, &c);
    return fj_avg_inverter_cs(c, s, U0, u_d, u_q);
}

void fj_measure_ideal(const fj_plant *p, const double *x, const double *xdot, int j, fjc_meas *meas) {
    fj_measure_ideal_impl(p, x, xdot, j, meas, 1);
}

/* Test hook (not in the public headers; tests/test_golden.py declares it): the hot path's sin/cos (fj_sincos_rr)
 * of n arguments, so that its accuracy can be checked against an independent implementation. */
void fj_test_sincos(const double *x, int64_t n, double *s, double *c);
void fj_test_sincos(const double *x, int64_t n, double *s, double *c) {
    for (int64_t i = 0; i < n; ++i) fj_sincos_rr(x[i], &s[i], &c[i]);
}
