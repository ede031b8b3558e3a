/* Template (fjc_inst_impl.h): the sliding-mode phase switching law (docs/controllers.md §0; paper eq. 26-28, 31-32)
 * over the value type FJC_V. Instantiated for fjc_real by fjc_switching.c (fjc_switching_law) and for the batched
 * lanes by the simulator's lane units. Needs fjc_transform_tpl_impl.h of the same instance. No include guard.
 *   Omega_k = sigma_d cos theta_k - sigma_q sin theta_k,  theta_1 = theta_e, theta_2,3 = theta_e -/+ 2 pi/3
 *   s_k = -sign(Omega_k),  sign(x) = +1 for x > 0, -1 otherwise (Omega_k = 0 gives s_k = +1)
 * Omega_k is the phase-k component of the vector (sigma_d, -sigma_q) rotated by theta_e: inverse Park, then
 * inverse Clarke. */
static inline FJC_VINLINE void FJC_VN(fjc_switching_law_impl)(FJC_V sigma_d, FJC_V sigma_q, FJC_V cos_e, FJC_V sin_e,
                                                   FJC_VS s[3]) {
    FJC_V a, b, om[3];
    FJC_VN(fjc_inv_park)(cos_e, sin_e, sigma_d, sigma_q, &a, &b);
    FJC_VN(fjc_inv_clarke)(a, b, om);
    for (int k = 0; k < 3; ++k) s[k] = FJC_VSWITCH(om[k] > FJC_R(0.0));
}
