/* The PWM inverter leg model and the loss model, inline for the engine's sample loop (docs/drives.md §1-3).
 *
 * Carrier: centre-aligned (triangular) of period T_c, in each half period a V-shaped ramp: leg k is high (+U0) in the
 * first half from (T_c/2)(1 - d_a) to its end and in the second half from its start to (T_c/2) d_b, so its pulse of
 * width (T_c/2)(d_a + d_b) is centred on the middle of the period (d_a = d_b = d_k with one update per period).
 * The gate g(t) of each half thus has one edge: rising at e = (T_c/2)(1 - d) in the first half, falling at
 * e = (T_c/2) d in the second.
 *
 * Dead time t_d: both devices of the leg are off for t_d after each gate edge, and the phase current i_k flows
 * through a diode: to the -U0 rail if i_k > 0, to +U0 if i_k < 0. So the leg output is g(t) AND g(t - t_d) for
 * i_k > 0 (the rising edge delayed), g(t) OR g(t - t_d) for i_k < 0 (the falling edge delayed), g(t) for i_k = 0
 * (the sign of i_k taken at the start of the sample). Internal. */
#ifndef FJ_INVERTER_IMPL_H
#define FJ_INVERTER_IMPL_H
#include "fj_inverter.h"
#include <math.h>

/* the gate of a half period of parity h (0 first, 1 second) with duty d at half-local time tau in [0, T_c/2) */
static inline int fj_pwm_gate(int h, double d, double half, double tau) {
    return h == 0 ? tau >= half * (1.0 - d) : tau < half * d;
}
/* the edge of that half (half-local time) */
static inline double fj_pwm_edge(int h, double d, double half) { return h == 0 ? half * (1.0 - d) : half * d; }

/* leg output at half-local time tau of the current half (parity h, duty d; previous half duty d_prev, the other
 * parity), dead time td, current sign sg (+1, -1, 0) */
static inline int fj_pwm_leg(int h, double d, double d_prev, double half, double td, int sg, double tau) {
    const int g = fj_pwm_gate(h, d, half, tau);
    if (td <= 0.0 || sg == 0) return g;
    const double tl = tau - td;
    const int gd = tl >= 0.0 ? fj_pwm_gate(h, d, half, tl) : fj_pwm_gate(1 - h, d_prev, half, tl + half);
    return sg > 0 ? (g & gd) : (g | gd);
}

/* conduction power of a leg carrying i [W] */
static inline double fj_inv_cond(const fj_inverter_loss *l, double i) {
    const double a = fabs(i);
    return (l->V0 + l->r_on * a) * a;
}
/* energy of one transition of a leg carrying i at DC-link voltage U_dc [J] */
static inline double fj_inv_sw(const fj_inverter_loss *l, double U_dc, double i) {
    return l->E_sw > 0.0 ? l->E_sw * (U_dc / l->U_ref) * (fabs(i) / l->I_ref) : 0.0;
}
#endif
