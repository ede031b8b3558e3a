/* docs/controllers.md §4: sliding-mode estimator (paper eq. 33-34, 39-41, appendix 1A-1M, Fig. A3) with the
 * §1 sliding-mode current loop. Design model: tau_ddot + a tau + d = b tau_m. The law is the template
 * fjc_sme_tpl_impl.h, shared with the simulator's batched lanes. */
#include "fjc_sme.h"
#include "fjc_math_impl.h"
#include "fjc_switching.h"
#include "fjc_transform_impl.h"
#include "fjc_inst_impl.h"
#include "fjc_sme_tpl_impl.h"

fjc_status fjc_sme_init(const fjc_sme_params *p, fjc_sme_coeffs *c) {
    if (!FJC_POS(p->c0) || !FJC_POS(p->c1) || !FJC_POS(p->M_s) || !FJC_POS(p->mu) || !FJC_POS(p->i_max) ||
        !FJC_POS(p->k_t) || !FJC_NONNEG(p->a_hat) || !FJC_POS(p->b_hat) || !FJC_POS(p->T_s))
        return FJC_EARG;
    c->inv_b_hat = FJC_R(1.0) / p->b_hat;
    c->inv_k_t = FJC_R(1.0) / p->k_t;
    c->Ts_over_mu = p->T_s / p->mu;
    return FJC_OK;
}

/* The float build keeps the observer relative to the measurement. The observer's switching decision is the sign of
 * z - tau_dot, a difference of two numbers of the size of tau_dot (10^3 N m/s and more) whose sliding band is only
 * M_s T_s wide (2 N m/s for the defaults): a float z carries a rounding error of half an ulp of tau_dot every
 * sample, enough to flip a decision now and then, after which the observer's chattering (and w, and i_q*) runs out
 * of phase with the double build's. So the float state is d = z - tau_dot_prev (tau_dot of the previous sample):
 *   z_k - tau_dot_k = d_k + (tau_dot_prev - tau_dot_k)      (the difference of two close floats is exact)
 *   d_{k+1} = (z_k - tau_dot_k) + T_s (nu + b_hat tau_r + v)
 * the same recursion in exact arithmetic, rounded at the size of z - tau_dot instead of that of tau_dot. Likewise
 * w (of the size of M_s, 10^6) is summed with Kahan's compensation (w_lo), since its rounding enters z through
 * b_hat tau_r = -w. Replayed on the same measurements, this brings the float build's decisions from 95.1 % to
 * 99.8 % agreement with the double build's (docs/embedded.md §4). The double build keeps z and w plainly. */
void fjc_sme_reset(fjc_sme_state *s, const fjc_meas *in0) {
#ifdef FJC_SINGLE_PRECISION
    s->z = FJC_R(0.0); /* d(0) = z(0) - tau_dot(0) = 0 */
    s->tau_dot_prev = in0->tau_dot;
    s->w_lo = FJC_R(0.0);
#else
    s->z = in0->tau_dot; /* z(0) = tau_dot(0) */
#endif
    s->w = FJC_R(0.0);   /* w(0) = 0 */
}

fjc_status fjc_sme_step(const fjc_sme_params *p, const fjc_sme_coeffs *c, fjc_sme_state *s, const fjc_meas *in,
                        fjc_out *out) {
    fjc_sme_law(p, c, s, in, out);
    return FJC_OK;
}
