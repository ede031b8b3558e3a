/* Per-sample bookkeeping of one joint, internal: the full-rate accumulators and the record row. */
#ifndef FJ_RECORD_H
#define FJ_RECORD_H
#include "fj_engine_impl.h"
#include "fj_integrator_impl.h"

/* The terminal voltages of a record row (fj_inverter_terminal). Out of line: record rows only. */
static FJ_COLD void fj_record_voltages(const fj_model *m, const fj_data *d, int j, const fjc_meas *truth, double *r,
                                       int n) {
    double v[3];
    fj_inverter_terminal(&m->plant.inverter[j], &m->inv_c[j], &d->inv[j], truth->cos_e, truth->sin_e, d->u_d[j],
                         d->u_q[j], v);
    r[FJ_REC_V_A * n + j] = v[0];
    r[FJ_REC_V_B * n + j] = v[1];
    r[FJ_REC_V_C * n + j] = v[2];
    r[FJ_REC_Q_REF * n + j] = 0.0; /* the task instance writes the motion over it (fj_step.c: record_motion) */
    r[FJ_REC_T_W * n + j] = 0.0;   /* the thermal stage writes the temperatures over them (fj_step_thermal.c) */
    r[FJ_REC_T_H * n + j] = 0.0;
}

/* The record row of joint j at t_k (layout fj_rec_var; truth: the true signals, meas: what the controller saw, out:
 * the drive's output; the state, voltages and inverter state of d). Also the batched lanes' writer of their rows. */
static inline FJ_ALWAYS_INLINE void fj_record_row(const fj_model *m, const fj_data *d, int j, const fjc_meas *truth,
                                                  const fjc_meas *meas, const fjc_out *out, double *r, const int n) {
    const fj_joint *jp = &m->plant.joint[j];
    const double iq = d->x[5 * n + j];
    const double emf = jp->lambda0 * jp->P * jp->gamma * d->x[3 * n + j];
    const double id = d->x[4 * n + j];
    r[FJ_REC_Q * n + j] = d->x[j];
    r[FJ_REC_Q_DOT * n + j] = d->x[n + j];
    r[FJ_REC_THETA * n + j] = d->x[2 * n + j];
    r[FJ_REC_THETA_DOT * n + j] = d->x[3 * n + j];
    r[FJ_REC_I_D * n + j] = id;
    r[FJ_REC_I_Q * n + j] = iq;
    r[FJ_REC_TAU * n + j] = truth->tau;
    r[FJ_REC_TAU_DOT * n + j] = truth->tau_dot;
    r[FJ_REC_TAU_DDOT * n + j] = truth->tau_ddot;
    r[FJ_REC_TAU_MEAS * n + j] = meas->tau;
    r[FJ_REC_TAU_DOT_MEAS * n + j] = meas->tau_dot;
    r[FJ_REC_TAU_DDOT_MEAS * n + j] = meas->tau_ddot;
    r[FJ_REC_TAU_REF * n + j] = meas->ref.tau_d;
    r[FJ_REC_TAU_REF_DOT * n + j] = meas->ref.tau_d_dot;
    r[FJ_REC_U_D * n + j] = d->u_d[j];
    r[FJ_REC_U_Q * n + j] = d->u_q[j];
    r[FJ_REC_SIGMA_D * n + j] = out->sigma_d;
    r[FJ_REC_SIGMA_Q * n + j] = out->sigma_q;
    r[FJ_REC_I_Q_REF * n + j] = out->i_q_ref;
    r[FJ_REC_AUX * n + j] = out->aux;
    const int8_t *sw = d->inv[j].s;
    r[FJ_REC_S1 * n + j] = sw[0];
    r[FJ_REC_S2 * n + j] = sw[1];
    r[FJ_REC_S3 * n + j] = sw[2];
    /* phase currents i_k = i_d cos theta_k - i_q sin theta_k */
    double ia, ib, ip[3];
    fjc_inv_park(truth->cos_e, truth->sin_e, id, iq, &ia, &ib);
    fjc_inv_clarke(ia, ib, ip);
    r[FJ_REC_I_A * n + j] = ip[0];
    r[FJ_REC_I_B * n + j] = ip[1];
    r[FJ_REC_I_C * n + j] = ip[2];
    r[FJ_REC_EMF * n + j] = emf;
    r[FJ_REC_TAU_REF_DDOT * n + j] = meas->ref.tau_d_ddot;
    r[FJ_REC_I_D_MEAS * n + j] = meas->i_d;
    r[FJ_REC_I_Q_MEAS * n + j] = meas->i_q;
    r[FJ_REC_COS_E_MEAS * n + j] = meas->cos_e;
    r[FJ_REC_SIN_E_MEAS * n + j] = meas->sin_e;
    r[FJ_REC_P_INV * n + j] = d->inv[j].p_loss;
    fj_record_voltages(m, d, j, truth, r, n);
}

/* Accumulators of joint j at t_k (true signals `truth`, the drive's output `out`, the reference tau_d), and the
 * record row `r` when not NULL (layout fj_rec_var; meas: what the controller saw; the switch or leg states of the
 * inverter). */
static inline FJ_ALWAYS_INLINE void fj_account(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *truth,
                                               const fjc_meas *meas, const fjc_out *out, double *r, const int n) {
    const fj_joint *jp = &m->plant.joint[j];
    fj_accum *a = &d->acc[j];
    const double iq = d->x[5 * n + j];
    const double emf = jp->lambda0 * jp->P * jp->gamma * d->x[3 * n + j];
    const double abs_iq = fabs(iq), abs_emf = fabs(emf);
    a->peak_abs_iq = abs_iq > a->peak_abs_iq ? abs_iq : a->peak_abs_iq;
    a->peak_abs_emf = abs_emf > a->peak_abs_emf ? abs_emf : a->peak_abs_emf;
    a->n_emf_over += abs_emf > m->plant.u_max[j];
    a->n_out_band += (fabs(out->sigma_d) > m->band_d[j]) | (fabs(out->sigma_q) > m->band_q[j]);
    const double e = meas->ref.tau_d - truth->tau;
    a->sum_e2 += e * e;
    if (t >= m->t_steady) {
        a->sum_e2_steady += e * e;
        if (fabs(e) > a->max_abs_e_steady) a->max_abs_e_steady = fabs(e);
        a->n_steady += 1;
    }
    if (r) fj_record_row(m, d, j, truth, meas, out, r, n);
}

/* The finite check of joint j's sample inputs and outputs, folded into the once-per-sample state check (fj_step.c):
 * v - v is 0 for a finite v and NaN for NaN or Inf, and NaN survives the sums. It covers the reference and its rates,
 * the measurement the drive saw (tau and its rates, i_d, i_q, theta_e and its cos/sin) and the drive's outputs
 * (sigma_d, sigma_q, i_q*, aux); fin[0] + fin[1] is 0 while all are finite (which one failed is found afterwards,
 * off the hot path). With GCC/Clang two entries at a time: fjc_meas and fjc_out hold them contiguously (checked
 * below); the sums are only compared with 0, so their order does not matter. */
#if defined(__GNUC__) && !defined(FJC_SINGLE_PRECISION)
#include <stddef.h>
_Static_assert(offsetof(fjc_meas, ref) == 8 * sizeof(double) && sizeof(fjc_meas) == 12 * sizeof(double),
               "fjc_meas: 8 measured values, then the reference's 4");
_Static_assert(offsetof(fjc_out, sigma_q) == offsetof(fjc_out, sigma_d) + sizeof(double) &&
                   offsetof(fjc_out, aux) == offsetof(fjc_out, sigma_d) + 3 * sizeof(double),
               "fjc_out: sigma_d, sigma_q, i_q_ref, aux contiguous");
typedef fj_v2d fj_fin;
#define FJ_FIN_ZERO {0.0, 0.0}
static inline fj_v2d fj_nf2(const unsigned char *p) {
    fj_v2d v;
    memcpy(&v, p, sizeof v);
    return v - v;
}
static inline FJ_ALWAYS_INLINE void fj_finite_terms(const fjc_meas *meas, const fjc_out *out, fj_fin *fin) {
    const unsigned char *pm = (const unsigned char *)meas, *po = (const unsigned char *)out + offsetof(fjc_out, sigma_d);
    *fin += ((fj_nf2(pm) + fj_nf2(pm + 16)) + (fj_nf2(pm + 32) + fj_nf2(pm + 48))) +
            ((fj_nf2(pm + 64) + fj_nf2(pm + 80)) + (fj_nf2(po) + fj_nf2(po + 16)));
}
static inline double fj_fin_sum(fj_fin f) { return f[0] + f[1]; }
#else
typedef double fj_fin;
#define FJ_FIN_ZERO 0.0
static inline FJ_ALWAYS_INLINE void fj_finite_terms(const fjc_meas *meas, const fjc_out *out, fj_fin *fin) {
    const fjc_ref *r = &meas->ref;
    *fin += (double)((r->tau_d - r->tau_d) + (r->tau_d_dot - r->tau_d_dot)) +
            (double)((r->tau_d_ddot - r->tau_d_ddot) + (r->tau_d_dddot - r->tau_d_dddot)) +
            (double)((meas->tau - meas->tau) + (meas->tau_dot - meas->tau_dot)) +
            (double)((meas->tau_ddot - meas->tau_ddot) + (meas->i_d - meas->i_d)) +
            (double)((meas->i_q - meas->i_q) + (meas->theta_e - meas->theta_e)) +
            (double)((meas->cos_e - meas->cos_e) + (meas->sin_e - meas->sin_e)) +
            (double)((out->sigma_d - out->sigma_d) + (out->sigma_q - out->sigma_q)) +
            (double)((out->i_q_ref - out->i_q_ref) + (out->aux - out->aux));
}
static inline double fj_fin_sum(fj_fin f) { return f; }
#endif
#endif
