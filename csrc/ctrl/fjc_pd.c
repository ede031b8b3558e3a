/* docs/controllers.md §2: PD torque controller with the §1 sliding-mode current loop (paper eq. 8, Fig. A1). */
#include "fjc_pd.h"
#include "fjc_math_impl.h"
#include "fjc_switching.h"

fjc_status fjc_pd_init(const fjc_pd_params *p, fjc_pd_coeffs *c) {
    /* gains may be zero but not negative or non-finite; i_max and T_s strictly positive */
    if (!FJC_NONNEG(p->k_p) || !FJC_NONNEG(p->k_d) || !FJC_POS(p->i_max) || !FJC_POS(p->T_s)) return FJC_EARG;
    c->inv_i_max = FJC_R(1.0) / p->i_max;
    return FJC_OK;
}

void fjc_pd_reset(fjc_pd_state *s) { s->i_q_ref = FJC_R(0.0); }

fjc_status fjc_pd_step(const fjc_pd_params *p, const fjc_pd_coeffs *c, fjc_pd_state *s, const fjc_meas *in,
                       fjc_out *out) {
    /* e = tau_d - tau, e_dot = tau_d_dot - tau_dot */
    const fjc_real e = in->ref.tau_d - in->tau;
    const fjc_real e_dot = in->ref.tau_d_dot - in->tau_dot;
    /* v = k_p e + k_d e_dot   [erratum E4, docs/errata.md: the paper's eq. 8 has the opposite sign] */
    const fjc_real v = p->k_p * e + p->k_d * e_dot;
    /* i_q* = i_max tanh(v / i_max): continuous saturation */
    const fjc_real iq_ref = p->i_max * FJC_TANH(v * c->inv_i_max);
    /* §1 current loop: sigma_d = i_d - 0, sigma_q = i_q - i_q* */
    out->sigma_d = in->i_d;
    out->sigma_q = in->i_q - iq_ref;
    out->i_q_ref = iq_ref;
    out->aux = FJC_R(0.0);
    fjc_switching_law(out->sigma_d, out->sigma_q, in->cos_e, in->sin_e, out->s);
    s->i_q_ref = iq_ref;
    return FJC_OK;
}
