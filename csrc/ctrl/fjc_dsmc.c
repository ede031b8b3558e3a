/* docs/controllers.md §3: direct sliding-mode control of the inverter switches (paper eq. 15, 30-32, Fig. A2).
 *   sigma_q = s_tau = (tau_ddot - tau_d_ddot) + c1 (tau_dot - tau_d_dot) + c0 (tau - tau_d)
 *   sigma_d = s_d   = kappa (i_d - 0)
 * [erratum E5, docs/errata.md: the paper's eq. 15 and 30 are inconsistent with its eq. 16-19; this s_tau is the
 * consistent one.] */
#include "fjc_dsmc.h"
#include "fjc_math_impl.h"
#include "fjc_switching.h"

fjc_status fjc_dsmc_init(const fjc_dsmc_params *p, fjc_dsmc_coeffs *c) {
    if (!FJC_POS(p->c0) || !FJC_POS(p->c1) || !FJC_POS(p->kappa) || !FJC_POS(p->T_s)) return FJC_EARG;
    c->c0 = p->c0;
    c->c1 = p->c1;
    c->kappa = p->kappa;
    return FJC_OK;
}

void fjc_dsmc_reset(fjc_dsmc_state *s) { s->sigma_q = FJC_R(0.0); }

fjc_status fjc_dsmc_step(const fjc_dsmc_params *p, const fjc_dsmc_coeffs *c, fjc_dsmc_state *s,
                         const fjc_meas *in, fjc_out *out) {
    (void)p;
    const fjc_real s_tau = (in->tau_ddot - in->ref.tau_d_ddot) + c->c1 * (in->tau_dot - in->ref.tau_d_dot) +
                           c->c0 * (in->tau - in->ref.tau_d);
    out->sigma_d = c->kappa * in->i_d;
    out->sigma_q = s_tau;
    out->i_q_ref = FJC_R(0.0);
    out->aux = FJC_R(0.0);
    fjc_switching_law(out->sigma_d, out->sigma_q, in->cos_e, in->sin_e, out->s);
    s->sigma_q = s_tau;
    return FJC_OK;
}
