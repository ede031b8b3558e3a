/* Clarke and Park transforms (amplitude-invariant), the only copy in flexjoint: the controllers, the inverter
 * models, the sensors and the recorder all use these. Inline, so that the simulator's hot path and an MCU build
 * pay no call. Angles enter as c = cos theta_e, s = sin theta_e; the three phases sit at
 * theta_1 = theta_e, theta_{2,3} = theta_e -/+ 2 pi/3, so that
 *   cos theta_{2,3} = -c/2 +/- r3 s,   sin theta_{2,3} = -s/2 -/+ r3 c,   r3 = sqrt(3)/2. */
#ifndef FJC_TRANSFORM_H
#define FJC_TRANSFORM_H

#include "fjc_math_impl.h"

#define FJC_SQRT3_2 FJC_R(0.86602540378443864676)

/* Park of three phase quantities x_k onto the rotor frame:
 *   x_d = (2/3) sum_k x_k cos theta_k,   x_q = -(2/3) sum_k x_k sin theta_k.
 * With a = x1 - (x2 + x3)/2 and b = r3 (x2 - x3): sum x_k cos theta_k = a c + b s, sum x_k sin theta_k = a s - b c. */
static inline void fjc_park(fjc_real c, fjc_real s, fjc_real x1, fjc_real x2, fjc_real x3, fjc_real *x_d,
                            fjc_real *x_q) {
    const fjc_real a = x1 - FJC_R(0.5) * (x2 + x3);
    const fjc_real b = FJC_SQRT3_2 * (x2 - x3);
    *x_d = (FJC_R(2.0) / FJC_R(3.0)) * (a * c + b * s);
    *x_q = -(FJC_R(2.0) / FJC_R(3.0)) * (a * s - b * c);
}

/* Inverse Park onto the stationary alpha-beta frame: x_alpha = x_d c - x_q s, x_beta = x_d s + x_q c. */
static inline void fjc_inv_park(fjc_real c, fjc_real s, fjc_real x_d, fjc_real x_q, fjc_real *x_alpha,
                                fjc_real *x_beta) {
    *x_alpha = x_d * c - x_q * s;
    *x_beta = x_d * s + x_q * c;
}

/* Inverse Clarke: the phase quantities of an alpha-beta vector,
 *   x_1 = x_alpha,  x_{2,3} = -x_alpha/2 +/- r3 x_beta   (so x_k = x_d cos theta_k - x_q sin theta_k). */
static inline void fjc_inv_clarke(fjc_real x_alpha, fjc_real x_beta, fjc_real x[3]) {
    x[0] = x_alpha;
    x[1] = FJC_R(-0.5) * x_alpha + FJC_SQRT3_2 * x_beta;
    x[2] = FJC_R(-0.5) * x_alpha - FJC_SQRT3_2 * x_beta;
}

#endif
