/* The sliding-mode phase switching law (docs/controllers.md §0; paper eq. 26-28, 31-32). Sources: fjc_switching.c. */
#ifndef FJC_SWITCHING_H
#define FJC_SWITCHING_H

#include "fjc.h"

/* s_k = -sign(Omega_k), Omega_k = sigma_d cos theta_k - sigma_q sin theta_k (sign(0) = -1, so Omega_k = 0 gives
 * s_k = +1). cos_e, sin_e: cos/sin of the electrical angle theta_e = theta_1. */
void fjc_switching_law(fjc_real sigma_d, fjc_real sigma_q, fjc_real cos_e, fjc_real sin_e, int8_t s[3]);

#endif
