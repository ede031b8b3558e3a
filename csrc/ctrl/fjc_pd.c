/* docs/controllers.md §2: PD torque controller with the §1 sliding-mode current loop (paper eq. 8, Fig. A1). The
 * law is the template fjc_pd_tpl_impl.h, shared with the simulator's batched lanes. */
#include "fjc_pd.h"
#include "fjc_math_impl.h"
#include "fjc_switching.h"
#include "fjc_transform_impl.h"
#include "fjc_inst_impl.h"
#include "fjc_pd_tpl_impl.h"

fjc_status fjc_pd_init(const fjc_pd_params *p, fjc_pd_coeffs *c) {
    /* gains may be zero but not negative or non-finite; i_max and T_s strictly positive */
    if (!FJC_NONNEG(p->k_p) || !FJC_NONNEG(p->k_d) || !FJC_POS(p->i_max) || !FJC_POS(p->T_s)) return FJC_EARG;
    c->inv_i_max = FJC_R(1.0) / p->i_max;
    return FJC_OK;
}

void fjc_pd_reset(fjc_pd_state *s) { s->i_q_ref = FJC_R(0.0); }

fjc_status fjc_pd_step(const fjc_pd_params *p, const fjc_pd_coeffs *c, fjc_pd_state *s, const fjc_meas *in,
                       fjc_out *out) {
    fjc_pd_law(p, c, s, in, out);
    return FJC_OK;
}
