/* A PI torque controller written from scratch (docs/your-controller.md): a PI law on the torque error, with a
 * damping term on its rate, gives the q-current reference; PI current loops give the dq voltages, which the
 * joint's averaged inverter applies.
 *
 *   e = tau_d - tau,  e_dot = tau_d_dot - tau_dot
 *   i_q* = sat(k_p e + k_d e_dot + x_tau, i_max),  x_tau += k_i T_s e   (held while i_q* is saturated)
 *   u_d  = k_c (0 - i_d) + x_d,                    x_d   += k_c w_c T_s (0 - i_d)
 *   u_q  = k_c (i_q* - i_q) + x_q,                 x_q   += k_c w_c T_s (i_q* - i_q)
 *   (u_d, u_q) limited to the circle |u| <= u_lim; the current integrators hold while it limits
 *
 * k_d = 0 is the plain PI: on an elastic joint it does not damp the motor's resonance on the spring, and the loop
 * oscillates (docs/your-controller.md §3 shows it). The current loops' gains come from the motor the drive is
 * configured with (env): C(s) = k_c (1 + (R/L) / s), k_c = L w_b, the PI's zero on the winding's pole, so that the
 * current loop closes at the bandwidth w_b [rad/s]. */
#include "fjc_user.h"

typedef struct {
    fjc_real k_p;    /* torque loop: proportional gain [A/(N m)], >= 0 */
    fjc_real k_i;    /* torque loop: integral gain [A/(N m s)], >= 0 */
    fjc_real k_d;    /* torque loop: damping gain on the error's rate [A s/(N m)], >= 0 */
    fjc_real i_max;  /* q-current limit [A], > 0 */
    fjc_real w_b;    /* current-loop bandwidth [rad/s], > 0 */
} pi_params;

typedef struct {
    fjc_real k_iT;   /* k_i T_s */
    fjc_real k_c;    /* current-loop gain L w_b [V/A] */
    fjc_real k_cT;   /* its integral gain per step, k_c (R / L) T_s [V/A] */
    fjc_real u_lim;  /* voltage limit: the circle inside the inverter's hexagon, (sqrt(3)/2) (4/3) U0 [V] */
} pi_coeffs;

typedef struct {
    fjc_real x_tau;  /* torque-loop integrator [A] */
    fjc_real x_d;    /* d-current integrator [V] */
    fjc_real x_q;    /* q-current integrator [V] */
} pi_state;

fjc_status pi_init(const pi_params *p, pi_coeffs *c, const fjc_user_env *env) {
    if (!FJC_NONNEG(p->k_p) || !FJC_NONNEG(p->k_i) || !FJC_NONNEG(p->k_d) || !FJC_POS(p->i_max) ||
        !FJC_POS(p->w_b))
        return FJC_EARG;
    c->k_iT = p->k_i * env->T_s;
    c->k_c = env->L * p->w_b;
    c->k_cT = c->k_c * (env->R / env->L) * env->T_s;
    c->u_lim = FJC_R(0.86602540378443864676) * env->u_max;
    return FJC_OK;
}

void pi_reset(const pi_params *p, const pi_coeffs *c, pi_state *s, const fjc_meas *in0) {
    (void)p, (void)c, (void)in0;
    s->x_tau = s->x_d = s->x_q = FJC_R(0.0);
}

void pi_step(const pi_params *p, const pi_coeffs *c, pi_state *s, const fjc_meas *in, fjc_user_out *out) {
    /* torque loop: i_q* with a clamped integrator */
    const fjc_real e = in->ref.tau_d - in->tau;
    const fjc_real e_dot = in->ref.tau_d_dot - in->tau_dot;
    fjc_real iq_ref = p->k_p * e + p->k_d * e_dot + s->x_tau;
    if (iq_ref > p->i_max) {
        iq_ref = p->i_max;
    } else if (iq_ref < -p->i_max) {
        iq_ref = -p->i_max;
    } else {
        s->x_tau += c->k_iT * e;
    }
    /* current loops */
    const fjc_real ed = -in->i_d, eq = iq_ref - in->i_q;
    fjc_real ud = c->k_c * ed + s->x_d, uq = c->k_c * eq + s->x_q;
    const fjc_real u2 = ud * ud + uq * uq;
    if (u2 > c->u_lim * c->u_lim) {
        const fjc_real k = c->u_lim / FJC_SQRT(u2);
        ud *= k;
        uq *= k;
        out->clipped = 1;
    } else {
        s->x_d += c->k_cT * ed;
        s->x_q += c->k_cT * eq;
    }
    out->u_d = ud;
    out->u_q = uq;
    out->sigma_d = ed;       /* diagnostics: the current errors and i_q* */
    out->sigma_q = -eq;
    out->i_q_ref = iq_ref;
    out->aux = s->x_tau;
}

FJC_USER_CONTROLLER(pi, FJC_USER_DQ);
