/* Direct sliding-mode control of the inverter switches (docs/controllers.md §3; paper eq. 15, 30-32, Fig. A2).
 * Sources: fjc_dsmc.c, fjc_switching.c. */
#ifndef FJC_DSMC_H
#define FJC_DSMC_H

#include "fjc.h"

typedef struct {
    fjc_real c0;     /* error stiffness [1/s^2], > 0 */
    fjc_real c1;     /* error damping [1/s], > 0 */
    fjc_real kappa;  /* scale of s_d = kappa i_d [N m/(A s^2)], > 0 */
    fjc_real T_s;    /* sample time [s], > 0 */
} fjc_dsmc_params;
typedef struct { fjc_real c0, c1, kappa; } fjc_dsmc_coeffs;
typedef struct { fjc_real sigma_q; } fjc_dsmc_state;

fjc_status fjc_dsmc_init(const fjc_dsmc_params *p, fjc_dsmc_coeffs *c);
void fjc_dsmc_reset(fjc_dsmc_state *s);
fjc_status fjc_dsmc_step(const fjc_dsmc_params *p, const fjc_dsmc_coeffs *c, fjc_dsmc_state *s,
                         const fjc_meas *in, fjc_out *out);

#endif
