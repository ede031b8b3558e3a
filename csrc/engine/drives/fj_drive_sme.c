/* Drive kind "sme" (and its single-precision twin "sme_f32"): the sliding-mode estimator with the sliding-mode
 * current loop (docs/controllers.md §4; the law is csrc/ctrl/fjc_sme.c). */
#include "fj_drive_impl.h"
#include "fjc_sme.h"

#if defined(FJ_LANES)
/* ------------------------------------------------------------------ the lanes (docs/batch.md §4): the law's
 * template on the lane images of its structs, in every lane the bits of the scalar step */
#include "fj_lanes_model_impl.h"
typedef struct {
    fj_vd c0, c1, M_s, mu, i_max, k_t, a_hat, b_hat, T_s;
} fjc_sme_params_lanes;
typedef struct {
    fj_vd inv_b_hat, inv_k_t, Ts_over_mu;
} fjc_sme_coeffs_lanes;
typedef struct {
    fj_vd z, w;
} fjc_sme_state_lanes;
FJ_LANES_AT(fjc_sme_params, c1);
FJ_LANES_AT(fjc_sme_params, M_s);
FJ_LANES_AT(fjc_sme_params, mu);
FJ_LANES_AT(fjc_sme_params, i_max);
FJ_LANES_AT(fjc_sme_params, k_t);
FJ_LANES_AT(fjc_sme_params, a_hat);
FJ_LANES_AT(fjc_sme_params, b_hat);
FJ_LANES_AT(fjc_sme_params, T_s);
FJ_LANES_SIZE(fjc_sme_params);
FJ_LANES_AT(fjc_sme_coeffs, inv_k_t);
FJ_LANES_AT(fjc_sme_coeffs, Ts_over_mu);
FJ_LANES_SIZE(fjc_sme_coeffs);
FJ_LANES_AT(fjc_sme_state, w);
FJ_LANES_SIZE(fjc_sme_state);
#include "fj_lanes_inst_impl.h"
#include "fjc_sme_tpl_impl.h"

static void lanes_step(const void *p, const void *c, void *s, fj_vd t, const fjc_meas_lanes *in, fjc_out_lanes *out,
                       fj_cmd_lanes *cmd) {
    (void)t, (void)cmd;
    fjc_sme_law_lanes(p, c, s, in, out);
}
FJ_DRIVE_LANES(sme) = {"sme", lanes_step};
#elif !defined(FJC_SINGLE_PRECISION)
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
