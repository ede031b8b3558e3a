/* Carrier-based modulation of a two-level three-phase inverter (docs/drives.md §1): a voltage command in the
 * stationary alpha-beta frame becomes three leg duty cycles d_k in [0, 1] (leg k on the +U0 rail for the fraction d_k
 * of the carrier period, so its mean terminal voltage is (2 d_k - 1) U0). Source: fjc_pwm.c. */
#ifndef FJC_PWM_H
#define FJC_PWM_H

#include "fjc.h"

typedef enum {
    FJC_MOD_SINE = 0,   /* sine-triangle: d_k = 1/2 + u_k / (2 U0); linear for |u| <= U0 */
    FJC_MOD_SVPWM = 1,  /* min-max zero-sequence injection: linear in the whole hexagon, |u| <= (2/sqrt3) U0 round */
    FJC_MOD_DUTY = 2    /* duties given directly (open-loop drive only) */
} fjc_modulation;

/* The duties of the command (u_alpha, u_beta) for leg voltages +/-U0. A command outside the mode's linear range
 * (sine: max_k |u_k| > U0; svpwm: max_k u_k - min_k u_k > 2 U0, outside the hexagon) is scaled radially onto its
 * boundary (the angle is kept); returns 1 then, else 0. Duties are clipped to [0, 1] against rounding. */
int fjc_modulate(int mode, fjc_real u_alpha, fjc_real u_beta, fjc_real U0, fjc_real duty[3]);
/* Radius of the largest circle the mode reproduces without distortion: sine U0, svpwm (2/sqrt3) U0. */
fjc_real fjc_mod_linear_limit(int mode, fjc_real U0);
/* Dead-time compensation: d_k += sign(i_k) t_d f_pwm (the mean voltage a dead time t_d removes from a leg carrying
 * i_k, docs/drives.md §2), clipped to [0, 1]. i_k = 0 leaves d_k. */
void fjc_deadtime_comp(const fjc_real i_phase[3], fjc_real td_fpwm, fjc_real duty[3]);

#endif
