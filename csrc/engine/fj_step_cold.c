/* The sample loop's parts off the hot path (fj_stages_impl.h): the protection's blocked sample, the ideal torque
 * sources' motor side, the failure reports, the motion column of the record rows. */
#include "fj_stages_impl.h"
#include <string.h>

/* The inverter's over-current protection at t_k (fj_inverter_guard). A blocked sample: the drive does not run, the
 * inverter applies the zero vector (all lower switches on) in its own kind: switch states -1, dq voltages 0, or leg
 * duties 0, with its transitions and losses accounted. Returns 1 if blocked. Off the hot path. */
FJ_COLD int fj_stage_guard(const fj_model *m, fj_data *d, int j, const fjc_meas *truth) {
    const fj_inverter *ip = &m->plant.inverter[j];
    const fj_inverter_coeffs *ic = &m->inv_c[j];
    fj_inverter_state *is = &d->inv[j];
    if (!fj_inverter_guard(ip, is, d->k, truth->cos_e, truth->sin_e, truth->i_d, truth->i_q)) return 0;
    static const int8_t low[3] = {-1, -1, -1};
    const double zero[3] = {0.0, 0.0, 0.0};
    fj_inverter_out o;
    switch (ic->kind) {
    case FJ_INV_SWITCHED:
        fj_inverter_switched(ip, ic, is, d->k, low, truth->cos_e, truth->sin_e, truth->i_d, truth->i_q, m->T_s,
                             &d->u_d[j], &d->u_q[j], &o);
        break;
    case FJ_INV_AVERAGED:
        fj_inverter_averaged(ip, ic, is, 0.0, 0.0, truth->cos_e, truth->sin_e, truth->i_d, truth->i_q, m->T_s,
                             &d->u_d[j], &d->u_q[j], &o);
        break;
    default: /* FJ_INV_PWM, FJ_INV_PWM_AVERAGED: the duty registers at 0 from this sample's start */
        fj_inverter_begin(ic, is, d->k);
        fj_inverter_block_pwm(is);
        fj_inverter_pwm(ip, ic, is, d->k, 0, zero, truth->cos_e, truth->sin_e, truth->i_d, truth->i_q, m->T_s,
                        &d->u_d[j], &d->u_q[j], &o);
        break;
    }
    fj_accum *a = &d->acc[j];
    a->n_transitions += o.n_tr;
    if (ic->loss_on) {
        a->e_inv += o.e_loss;
        a->e_inv_sw += o.e_sw;
    }
    return 1;
}

/* the motor side of every ideal torque source set to its joint's tau_d of the sample (fj_plant_ideal_hold) */
FJ_COLD void fj_ideal_hold(const fj_plant_coeffs *p, int n, double *x, const fjc_ref *const *rp) {
    double tau_d[FJ_MAX_JOINTS];
    for (int j = 0; j < n; ++j) tau_d[j] = rp[j]->tau_d;
    fj_plant_ideal_hold(p, n, x, tau_d);
}

/* ------------------------------------------------------------------ failures */
FJ_COLD fj_status fj_diverged(const fj_model *m, fj_data *d, const double *x_last, const double *x_bad) {
    memcpy(d->fail_x_prev, x_last, sizeof(double) * m->nx);
    memcpy(d->fail_x, x_bad, sizeof(double) * m->nx);
    memcpy(d->x, x_bad, sizeof(double) * m->nx);
    d->fail_src = FJ_FAIL_STATE;
    d->k += 1;
    d->t = (double)d->k * m->T_s;
    d->fail_t = d->t;
    d->fail_k = d->k;
    return FJ_ENONFINITE;
}

static int finite_n(const double *v, int nv) {
    for (int i = 0; i < nv; ++i)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* The reference, measurement or drive output of sample k (the state x at t_k still finite) was not finite: stop at
 * t_k with that state (fail_x = fail_x_prev = x). fail_src names the first of them that was not finite, the
 * measurement read again (the sensing layer caches the reading of sample k, so no new noise is drawn). */
FJ_COLD fj_status fj_diverged_inputs(const fj_model *m, fj_data *d, const double *x, const fjc_ref *const *ref) {
    const int n = m->n;
    int src = FJ_FAIL_OUT;
    double dx[FJ_MAX_STATE];
    fj_mech_at(&m->plant, x, dx);
    for (int j = 0; j < n && src == FJ_FAIL_OUT; ++j) {
        const double r[4] = {ref[j]->tau_d, ref[j]->tau_d_dot, ref[j]->tau_d_ddot, ref[j]->tau_d_dddot};
        if (!finite_n(r, 4)) src = FJ_FAIL_REF;
    }
    for (int j = 0; j < n && src == FJ_FAIL_OUT; ++j) {
        fjc_meas truth, meas;
        fj_measure_ideal_impl(&m->plant, x, dx, j, &truth, 1);
        fj_sense(&m->sensing[j], &m->plant, j, &d->sens[j], d->k, x, &truth, &meas);
        const double v[8] = {meas.tau, meas.tau_dot, meas.tau_ddot, meas.i_d, meas.i_q, meas.theta_e, meas.cos_e,
                             meas.sin_e};
        if (!finite_n(v, 8)) src = FJ_FAIL_MEAS;
    }
    d->fail_src = src;
    memcpy(d->fail_x_prev, x, sizeof(double) * m->nx);
    memcpy(d->fail_x, x, sizeof(double) * m->nx);
    if (x != d->x) memcpy(d->x, x, sizeof(double) * m->nx);
    d->t = (double)d->k * m->T_s;
    d->fail_t = d->t;
    d->fail_k = d->k;
    return FJ_ENONFINITE;
}

/* The record rows row0 .. rec_count - 1, written by a piece of the loop that started at sample k0: each row's
 * q_ref is the outer loop's motion q_d at the row's t_k (the first record instant at or after k0, then every
 * record_every samples). */
void fj_record_motion(const fj_model *m, fj_data *d, int64_t k0, int64_t row0) {
    const int n = m->n;
    if (!d->rec) return;
    const int64_t e = m->record_every;
    int64_t k = k0 + (e - k0 % e) % e;
    for (int64_t r = row0; r < d->rec_count; ++r, k += e) {
        double q_d[FJ_MAX_JOINTS], qd_d[FJ_MAX_JOINTS], qdd_d[FJ_MAX_JOINTS];
        fj_outer_motion(&m->outer, n, (double)k * m->T_s, q_d, qd_d, qdd_d);
        double *row = d->rec + r * FJ_NREC * n;
        for (int j = 0; j < n; ++j) row[FJ_REC_Q_REF * n + j] = q_d[j];
    }
}
