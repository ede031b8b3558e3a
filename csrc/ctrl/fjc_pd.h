/* PD torque controller with the sliding-mode current loop (docs/controllers.md §1-2; paper eq. 8, Fig. A1).
 * Sources: fjc_pd.c, fjc_switching.c. */
#ifndef FJC_PD_H
#define FJC_PD_H

#include "fjc.h"

typedef struct {
    fjc_real k_p;    /* proportional gain [A/(N m)], >= 0 */
    fjc_real k_d;    /* derivative gain [A s/(N m)], >= 0 */
    fjc_real i_max;  /* current saturation [A], > 0 */
    fjc_real T_s;    /* sample time [s], > 0 */
} fjc_pd_params;
typedef struct { fjc_real inv_i_max; } fjc_pd_coeffs;
typedef struct { fjc_real i_q_ref; } fjc_pd_state;

/* Validates p (FJC_EARG if a field is out of range) and derives c. */
fjc_status fjc_pd_init(const fjc_pd_params *p, fjc_pd_coeffs *c);
void fjc_pd_reset(fjc_pd_state *s);
fjc_status fjc_pd_step(const fjc_pd_params *p, const fjc_pd_coeffs *c, fjc_pd_state *s, const fjc_meas *in,
                       fjc_out *out);

#endif
