/* Drive kind "sme" (and its single-precision twin "sme_f32"): the sliding-mode estimator with the sliding-mode
 * current loop (docs/controllers.md §4; the law is csrc/ctrl/fjc_sme.c). */
#include "fj_drive_impl.h"
#include "fjc_sme.h"

#ifndef FJC_SINGLE_PRECISION
FJ_DRIVE_FITS(fjc_sme_coeffs, fj_drive_coeffs);
FJ_DRIVE_FITS(fjc_sme_state, fj_drive_state);

static fj_status init(void *params, void *coeffs, const fj_drive_env *env, double *band_d, double *band_q,
                      fj_error *err) {
    fjc_sme_params *q = params;
    q->T_s = env->T_u;
    if (fjc_sme_init(q, coeffs) != FJC_OK) {
        const fj_param_ref ps[] = {{"c0", q->c0, 0}, {"c1", q->c1, 0}, {"M_s", q->M_s, 0}, {"mu", q->mu, 0},
                                   {"i_max", q->i_max, 0}, {"k_t", q->k_t, 0}, {"a_hat", q->a_hat, 1},
                                   {"b_hat", q->b_hat, 0}, {"T_s", q->T_s, 0}};
        return fj_drive_bad(err, env->j, "sme", ps, 9);
    }
    /* current surfaces: b = 1/L */
    *band_d = *band_q = fj_drive_umax2(env) / env->joint->L;
    return FJ_OK;
}
static void reset(const void *p, const void *c, void *s, const fjc_meas *in0, fj_cmd *cmd) {
    (void)p, (void)c, (void)cmd;
    fjc_sme_reset(s, in0);
}
static void step(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out, fj_cmd *cmd) {
    (void)t, (void)cmd;
    fjc_sme_step(p, c, s, in, out);
}
FJ_DRIVE(sme) = {"sme", FJ_OUT_SWITCH, 1, 1, "fjc_sme_params", "sme_f32", init, reset, step};

FJ_DRIVE_F32(sme, init, "c0", "c1", "M_s", "mu", "i_max", "k_t", "a_hat", "b_hat", "T_s") = {
    "sme_f32", FJ_OUT_SWITCH, 1, 1, "fjc_sme_params", NULL, sme_f32_init, sme_f32_reset, sme_f32_step};
#else
FJ_DRIVE_F32_BRIDGE(sme, 1)
#endif
