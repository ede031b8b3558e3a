/* The paper's direct sliding-mode controller (docs/controllers.md §3) written as a user controller: the same law as
 * the built-in drive "dsmc" (csrc/ctrl/fjc_dsmc.c), term for term, so that a scenario running this file gives the
 * built-in's results (tests/test_user_controllers.py, docs/your-controller.md §5).
 *   sigma_q = s_tau = (tau_ddot - tau_d_ddot) + c1 (tau_dot - tau_d_dot) + c0 (tau - tau_d)
 *   sigma_d = s_d   = kappa i_d
 *   s_k = -sign(Omega_k), Omega_k from (sigma_d, sigma_q) rotated by theta_e (fjc_switching_law) */
#include "fjc_switching.h"
#include "fjc_user.h"

typedef struct {
    fjc_real c0;    /* error stiffness [1/s^2], > 0 */
    fjc_real c1;    /* error damping [1/s], > 0 */
    fjc_real kappa; /* scale of s_d = kappa i_d [N m/(A s^2)], > 0 */
} dsmc_c_params;
typedef struct { fjc_real c0, c1, kappa; } dsmc_c_coeffs;
typedef struct { fjc_real sigma_q; } dsmc_c_state;

fjc_status dsmc_c_init(const dsmc_c_params *p, dsmc_c_coeffs *c, const fjc_user_env *env) {
    if (!FJC_POS(p->c0) || !FJC_POS(p->c1) || !FJC_POS(p->kappa) || !FJC_POS(env->T_s)) return FJC_EARG;
    c->c0 = p->c0;
    c->c1 = p->c1;
    c->kappa = p->kappa;
    return FJC_OK;
}

void dsmc_c_reset(const dsmc_c_params *p, const dsmc_c_coeffs *c, dsmc_c_state *s, const fjc_meas *in0) {
    (void)p, (void)c, (void)in0;
    s->sigma_q = FJC_R(0.0);
}

void dsmc_c_step(const dsmc_c_params *p, const dsmc_c_coeffs *c, dsmc_c_state *s, const fjc_meas *in,
                 fjc_user_out *out) {
    (void)p;
    const fjc_real s_tau = (in->tau_ddot - in->ref.tau_d_ddot) + c->c1 * (in->tau_dot - in->ref.tau_d_dot) +
                           c->c0 * (in->tau - in->ref.tau_d);
    out->sigma_d = c->kappa * in->i_d;
    out->sigma_q = s_tau;
    fjc_switching_law(out->sigma_d, out->sigma_q, in->cos_e, in->sin_e, out->s);
    s->sigma_q = s_tau;
}

FJC_USER_CONTROLLER(dsmc_c, FJC_USER_SWITCH);
