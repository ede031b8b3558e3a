/* Sliding-mode estimator with the sliding-mode current loop (docs/controllers.md §4; paper eq. 33-34, 39-41,
 * appendix 1A-1M, Fig. A3). Design model: tau_ddot + a tau + d = b tau_m. Sources: fjc_sme.c, fjc_switching.c. */
#ifndef FJC_SME_H
#define FJC_SME_H

#include "fjc.h"

typedef struct {
    fjc_real c0, c1;  /* pole placement [1/s^2], [1/s], > 0 */
    fjc_real M_s;     /* observer switching gain [N m/s^2], > 0 */
    fjc_real mu;      /* low-pass time constant of w [s], > 0 */
    fjc_real i_max;   /* current reference clip [A], > 0 */
    fjc_real k_t;     /* torque constant used for i_q* = tau_m / k_t [N m/A], > 0 */
    fjc_real a_hat;   /* nominal a [1/s^2], >= 0 */
    fjc_real b_hat;   /* nominal b [1/s^2], > 0 */
    fjc_real T_s;     /* sample time [s], > 0 */
} fjc_sme_params;
typedef struct { fjc_real inv_b_hat, inv_k_t, Ts_over_mu; } fjc_sme_coeffs;
#ifdef FJC_SINGLE_PRECISION
/* float build: z holds d = z - tau_dot of the previous sample, which tau_dot_prev keeps; w_lo is the compensation
 * of w's sum (fjc_sme.c explains why) */
typedef struct { fjc_real z, w, tau_dot_prev, w_lo; } fjc_sme_state;
#else
typedef struct { fjc_real z, w; } fjc_sme_state;
#endif

fjc_status fjc_sme_init(const fjc_sme_params *p, fjc_sme_coeffs *c);
/* z(0) = tau_dot(0): the reset takes the first measurement. */
void fjc_sme_reset(fjc_sme_state *s, const fjc_meas *in0);
fjc_status fjc_sme_step(const fjc_sme_params *p, const fjc_sme_coeffs *c, fjc_sme_state *s, const fjc_meas *in,
                        fjc_out *out);

#endif
