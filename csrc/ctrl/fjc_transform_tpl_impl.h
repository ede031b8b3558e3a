/* Template (fjc_inst_impl.h): Clarke and Park transforms over the value type FJC_V. Instantiated for fjc_real by
 * fjc_transform_impl.h (fjc_park, fjc_inv_park, fjc_inv_clarke: see there for the conventions) and for the batched
 * lanes by the simulator's lane units. No include guard: once per instance. */

/* Park of three phase quantities x_k onto the rotor frame:
 *   x_d = (2/3) sum_k x_k cos theta_k,   x_q = -(2/3) sum_k x_k sin theta_k.
 * With a = x1 - (x2 + x3)/2 and b = r3 (x2 - x3): sum x_k cos theta_k = a c + b s, sum x_k sin theta_k = a s - b c. */
static inline FJC_VINLINE void FJC_VN(fjc_park)(FJC_V c, FJC_V s, FJC_V x1, FJC_V x2, FJC_V x3, FJC_V *x_d,
                                                FJC_V *x_q) {
    const FJC_V a = x1 - FJC_R(0.5) * (x2 + x3);
    const FJC_V b = FJC_SQRT3_2 * (x2 - x3);
    *x_d = (FJC_R(2.0) / FJC_R(3.0)) * (a * c + b * s);
    *x_q = -(FJC_R(2.0) / FJC_R(3.0)) * (a * s - b * c);
}

/* Inverse Park onto the stationary alpha-beta frame: x_alpha = x_d c - x_q s, x_beta = x_d s + x_q c. */
static inline FJC_VINLINE void FJC_VN(fjc_inv_park)(FJC_V c, FJC_V s, FJC_V x_d, FJC_V x_q, FJC_V *x_alpha,
                                                    FJC_V *x_beta) {
    *x_alpha = x_d * c - x_q * s;
    *x_beta = x_d * s + x_q * c;
}

/* Inverse Clarke: the phase quantities of an alpha-beta vector,
 *   x_1 = x_alpha,  x_{2,3} = -x_alpha/2 +/- r3 x_beta   (so x_k = x_d cos theta_k - x_q sin theta_k). */
static inline FJC_VINLINE void FJC_VN(fjc_inv_clarke)(FJC_V x_alpha, FJC_V x_beta, FJC_V x[3]) {
    x[0] = x_alpha;
    x[1] = FJC_R(-0.5) * x_alpha + FJC_SQRT3_2 * x_beta;
    x[2] = FJC_R(-0.5) * x_alpha - FJC_SQRT3_2 * x_beta;
}
