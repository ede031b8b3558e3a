/* docs/controllers.md §0: the sliding-mode phase switching law (paper eq. 26-28, 31-32).
 *   Omega_k = sigma_d cos theta_k - sigma_q sin theta_k,  theta_1 = theta_e, theta_2,3 = theta_e -/+ 2 pi/3
 *   s_k = -sign(Omega_k),  sign(x) = +1 for x > 0, -1 otherwise (Omega_k = 0 gives s_k = +1)
 * Omega_k is the phase-k component of the vector (sigma_d, -sigma_q) rotated by theta_e: inverse Park, then
 * inverse Clarke. */
#include "fjc_switching.h"
#include "fjc_transform_impl.h"

void fjc_switching_law(fjc_real sigma_d, fjc_real sigma_q, fjc_real cos_e, fjc_real sin_e, int8_t s[3]) {
    fjc_real a, b, om[3];
    fjc_inv_park(cos_e, sin_e, sigma_d, sigma_q, &a, &b);
    fjc_inv_clarke(a, b, om);
    for (int k = 0; k < 3; ++k) s[k] = (int8_t)(om[k] > FJC_R(0.0) ? -1 : 1);
}
