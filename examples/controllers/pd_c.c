/* The paper's PD torque controller with the sliding-mode current loop (docs/controllers.md §1-2) written as a user
 * controller: the built-in drive "pd" (csrc/ctrl/fjc_pd.c) term for term, so that a scenario running this file gives
 * the built-in's results (tests/test_user_controllers.py).
 *   v = k_p e + k_d e_dot,  i_q* = i_max tanh(v / i_max),  sigma_d = i_d,  sigma_q = i_q - i_q*
 *   s_k = -sign(Omega_k) (fjc_switching_law) */
#include "fjc_switching.h"
#include "fjc_user.h"

typedef struct {
    fjc_real k_p;    /* proportional gain [A/(N m)], >= 0 */
    fjc_real k_d;    /* derivative gain [A s/(N m)], >= 0 */
    fjc_real i_max;  /* current saturation [A], > 0 */
} pd_c_params;
typedef struct { fjc_real inv_i_max; } pd_c_coeffs;
typedef struct { fjc_real i_q_ref; } pd_c_state;

fjc_status pd_c_init(const pd_c_params *p, pd_c_coeffs *c, const fjc_user_env *env) {
    if (!FJC_NONNEG(p->k_p) || !FJC_NONNEG(p->k_d) || !FJC_POS(p->i_max) || !FJC_POS(env->T_s)) return FJC_EARG;
    c->inv_i_max = FJC_R(1.0) / p->i_max;
    return FJC_OK;
}

void pd_c_reset(const pd_c_params *p, const pd_c_coeffs *c, pd_c_state *s, const fjc_meas *in0) {
    (void)p, (void)c, (void)in0;
    s->i_q_ref = FJC_R(0.0);
}

void pd_c_step(const pd_c_params *p, const pd_c_coeffs *c, pd_c_state *s, const fjc_meas *in, fjc_user_out *out) {
    const fjc_real e = in->ref.tau_d - in->tau;
    const fjc_real e_dot = in->ref.tau_d_dot - in->tau_dot;
    const fjc_real v = p->k_p * e + p->k_d * e_dot;
    const fjc_real iq_ref = p->i_max * FJC_TANH(v * c->inv_i_max);
    out->sigma_d = in->i_d;
    out->sigma_q = in->i_q - iq_ref;
    out->i_q_ref = iq_ref;
    fjc_switching_law(out->sigma_d, out->sigma_q, in->cos_e, in->sin_e, out->s);
    s->i_q_ref = iq_ref;
}

FJC_USER_CONTROLLER(pd_c, FJC_USER_SWITCH);
