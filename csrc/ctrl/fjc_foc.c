/* docs/drives.md §4: discrete-time PI current control with decoupling, back-EMF feed-forward and anti-windup
 * (conditional integration). */
#include "fjc_foc.h"
#include "fjc_math_impl.h"
#include "fjc_transform_impl.h"

/* The critically damped limit g = 1/4 has |T(e^{j theta})| = 1/sqrt2 at cos theta = 5/4 - sqrt(2)/4, theta = 0.45911. */
fjc_real fjc_foc_max_bandwidth(fjc_real T_s) { return FJC_R(0.45911145999924186) / T_s; }

/* Loop gain g for the -3 dB point at theta = omega_c T: with w = e^{2j theta} - e^{j theta} (the characteristic
 * polynomial z^2 - z + g on the unit circle minus g), |g / (w + g)|^2 = 1/2 gives g^2 - 2 w_r g - |w|^2 = 0. */
static fjc_real loop_gain(fjc_real theta) {
    const fjc_real wr = FJC_COS(FJC_R(2.0) * theta) - FJC_COS(theta);
    const fjc_real wi = FJC_SIN(FJC_R(2.0) * theta) - FJC_SIN(theta);
    return wr + FJC_SQRT(FJC_R(2.0) * wr * wr + wi * wi);
}

fjc_status fjc_foc_init(const fjc_foc_params *p, fjc_foc_coeffs *c) {
    if (!FJC_NONNEG(p->R) || !FJC_POS(p->L) || !FJC_NONNEG(p->lambda0) || !FJC_POS(p->bandwidth) ||
        !FJC_POS(p->u_lim) || !FJC_POS(p->T_s))
        return FJC_EARG;
    if (p->bandwidth > fjc_foc_max_bandwidth(p->T_s)) return FJC_EARG;
    /* exact ZOH discretisation of L di/dt = u - R i over T: a = exp(-R T / L), b = (1 - a)/R (T/L for R = 0) */
    const fjc_real x = p->R * p->T_s / p->L;
    c->a = FJC_EXP(-x);
    c->b = x > FJC_R(0.0) ? (FJC_R(1.0) - c->a) / p->R : p->T_s / p->L;
    c->g = loop_gain(p->bandwidth * p->T_s);
    /* PI C(z) = k_p + k_i T/(z - 1) = k_p (z - (1 - k_i T/k_p))/(z - 1): its zero cancels the plant pole a, so with
     * the delay z^-1 the open loop is g/(z (z - 1)) */
    c->k_p = c->g / c->b;
    c->k_i = c->k_p * (FJC_R(1.0) - c->a) / p->T_s;
    return FJC_OK;
}

void fjc_foc_reset(fjc_foc_state *s) {
    s->I_d = s->I_q = FJC_R(0.0);
    s->theta_prev = s->omega_e = FJC_R(0.0);
    s->have_prev = 0;
}

static fjc_real wrap_pi(fjc_real a) {
    const fjc_real two_pi = FJC_R(6.283185307179586);
    return a - two_pi * FJC_FLOOR(a / two_pi + FJC_R(0.5));
}

int fjc_foc_step(const fjc_foc_params *p, const fjc_foc_coeffs *c, fjc_foc_state *s, fjc_real i_d, fjc_real i_q,
                 fjc_real i_d_ref, fjc_real i_q_ref, fjc_real theta_e, fjc_real c_e, fjc_real s_e, fjc_real *u_d,
                 fjc_real *u_q, fjc_real *u_alpha, fjc_real *u_beta) {
    /* speed from the angle difference (an encoder-based estimate; no speed sensor) */
    if (s->have_prev) s->omega_e = wrap_pi(theta_e - s->theta_prev) / p->T_s;
    s->theta_prev = theta_e;
    s->have_prev = 1;
    const fjc_real w = s->omega_e;
    const fjc_real e_d = i_d_ref - i_d, e_q = i_q_ref - i_q;
    /* PI + decoupling (-w L i_q, +w L i_d) + back-EMF (lambda0 w), the plant's L di/dt = u - R i +/- ... terms */
    const fjc_real vd = c->k_p * e_d + s->I_d - w * p->L * i_q;
    const fjc_real vq = c->k_p * e_q + s->I_q + w * p->L * i_d + p->lambda0 * w;
    /* voltage limit: radial scaling onto the circle |u| = u_lim */
    const fjc_real mag = FJC_SQRT(vd * vd + vq * vq);
    const fjc_real scale = mag > p->u_lim ? p->u_lim / mag : FJC_R(1.0);
    *u_d = vd * scale;
    *u_q = vq * scale;
    /* anti-windup by conditional integration: while the limit is active, an axis integrates only if that moves its
     * command back towards the inside (e and the command of opposite signs) */
    const int sat = scale < FJC_R(1.0);
    if (!sat || e_d * vd < FJC_R(0.0)) s->I_d += c->k_i * p->T_s * e_d;
    if (!sat || e_q * vq < FJC_R(0.0)) s->I_q += c->k_i * p->T_s * e_q;
    /* applied over the next update period: the angle in its middle */
    const fjc_real dth = FJC_R(1.5) * w * p->T_s;
    const fjc_real cd = FJC_COS(dth), sd = FJC_SIN(dth);
    fjc_inv_park(c_e * cd - s_e * sd, s_e * cd + c_e * sd, *u_d, *u_q, u_alpha, u_beta);
    return scale < FJC_R(1.0);
}
