/* docs/controllers.md §3: direct sliding-mode control of the inverter switches (paper eq. 15, 30-32, Fig. A2). The
 * law (its surfaces and the switching law) is the template fjc_dsmc_tpl_impl.h, shared with the simulator's batched
 * lanes. */
#include "fjc_dsmc.h"
#include "fjc_math_impl.h"
#include "fjc_switching.h"
#include "fjc_transform_impl.h"
#include "fjc_inst_impl.h"
#include "fjc_dsmc_tpl_impl.h"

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
    fjc_dsmc_law(c, s, in, out);
    return FJC_OK;
}
