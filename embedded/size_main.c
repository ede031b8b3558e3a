/* The smallest program that uses one controller (init, reset, step), linked with --gc-sections: its size minus that
 * of the same program with FJC_SIZE_NONE is the controller's flash, library functions (libm) included
 * (docs/embedded.md §2). The inputs are volatile so that nothing is folded away. */
#include "fjc_dsmc.h"
#include "fjc_pd.h"
#include "fjc_sme.h"

static volatile fjc_real v_in = (fjc_real)0.25;
static volatile int v_out;

int main(void) {
    fjc_meas m;
    fjc_out o;
    m.tau = m.tau_dot = m.tau_ddot = m.i_d = m.i_q = m.theta_e = v_in;
    m.cos_e = m.sin_e = v_in;
    m.ref.tau_d = m.ref.tau_d_dot = m.ref.tau_d_ddot = m.ref.tau_d_dddot = v_in;
    o.s[0] = 0;
#if defined(FJC_SIZE_PD)
    static fjc_pd_params p;
    static fjc_pd_coeffs c;
    static fjc_pd_state s;
    p.k_p = p.k_d = p.i_max = p.T_s = v_in;
    if (fjc_pd_init(&p, &c) != FJC_OK) return 1;
    fjc_pd_reset(&s);
    fjc_pd_step(&p, &c, &s, &m, &o);
#elif defined(FJC_SIZE_DSMC)
    static fjc_dsmc_params p;
    static fjc_dsmc_coeffs c;
    static fjc_dsmc_state s;
    p.c0 = p.c1 = p.kappa = p.T_s = v_in;
    if (fjc_dsmc_init(&p, &c) != FJC_OK) return 1;
    fjc_dsmc_reset(&s);
    fjc_dsmc_step(&p, &c, &s, &m, &o);
#elif defined(FJC_SIZE_SME)
    static fjc_sme_params p;
    static fjc_sme_coeffs c;
    static fjc_sme_state s;
    p.c0 = p.c1 = p.M_s = p.mu = p.i_max = p.k_t = p.a_hat = p.b_hat = p.T_s = v_in;
    if (fjc_sme_init(&p, &c) != FJC_OK) return 1;
    fjc_sme_reset(&s, &m);
    fjc_sme_step(&p, &c, &s, &m, &o);
#endif
    v_out = o.s[0];
    return 0;
}
