/* Field-oriented current control: synchronous-frame PI current loops with decoupling and back-EMF feed-forward,
 * anti-windup (conditional integration) and a voltage limit, gains designed in discrete time from R, L and a bandwidth with the one-period
 * computational delay accounted for (docs/drives.md §4). Source: fjc_foc.c. */
#ifndef FJC_FOC_H
#define FJC_FOC_H

#include "fjc.h"

typedef struct {
    fjc_real R;          /* stator resistance of the design model [ohm], >= 0 */
    fjc_real L;          /* stator inductance of the design model [H], > 0 */
    fjc_real lambda0;    /* flux linkage for the back-EMF feed-forward [Wb], >= 0 */
    fjc_real bandwidth;  /* closed current-loop -3 dB bandwidth [rad/s], > 0, at most fjc_foc_max_bandwidth(T_s) */
    fjc_real u_lim;      /* voltage limit |u_dq| <= u_lim [V], > 0 (the modulator's linear range) */
    fjc_real T_s;        /* update period of the current loop [s], > 0 */
} fjc_foc_params;
typedef struct {
    fjc_real k_p;        /* proportional gain [V/A] */
    fjc_real k_i;        /* integral gain [V/(A s)] */
    fjc_real a, b;       /* ZOH model of the current over one period: i+ = a i + b u, a = exp(-R T/L) */
    fjc_real g;          /* loop gain k_p b: closed loop z^2 - z + g = 0 */
} fjc_foc_coeffs;
typedef struct {
    fjc_real I_d, I_q;        /* integrator states [V] */
    fjc_real theta_prev;      /* theta_e at the previous update [rad] */
    fjc_real omega_e;         /* electrical speed estimate (theta_e difference over T_s) [rad/s] */
    int have_prev;
} fjc_foc_state;

/* Largest designable bandwidth at update period T_s: the loop gain g = 1/4 (double closed-loop pole at z = 1/2,
 * the critically damped design), omega_max = 0.4591 / T_s [rad/s]. */
fjc_real fjc_foc_max_bandwidth(fjc_real T_s);
/* Validates p and designs the gains (docs/drives.md §4.2). */
fjc_status fjc_foc_init(const fjc_foc_params *p, fjc_foc_coeffs *c);
void fjc_foc_reset(fjc_foc_state *s);
/* One update at t_k: currents i_d, i_q and angle theta_e (cos/sin c_e, s_e) measured, references i_d*, i_q*.
 * Gives the dq voltage command (limited) and its alpha-beta components at the angle the rotor will have in the
 * middle of the next update period (theta_e + 1.5 omega_e T_s: the voltage is applied one period later).
 * Returns 1 when the voltage limit was active. */
int fjc_foc_step(const fjc_foc_params *p, const fjc_foc_coeffs *c, fjc_foc_state *s, fjc_real i_d, fjc_real i_q,
                 fjc_real i_d_ref, fjc_real i_q_ref, fjc_real theta_e, fjc_real c_e, fjc_real s_e, fjc_real *u_d,
                 fjc_real *u_q, fjc_real *u_alpha, fjc_real *u_beta);

#endif
