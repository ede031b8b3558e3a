/* Template (csrc/base/fj_inst_impl.h): the plant's derivative at the start and at the stage points of an RK4 step,
 * over the value type FJ_V. Instantiated for double by fj_integrator_impl.h and for the batched lanes by the lane
 * units of csrc/engine/lanes/. Needs the instance's plant template (fj_plant_tpl_impl.h) and math helpers. No
 * include guard. */

/* The mechanical derivative at the start of a step; keeps sin/cos of q (planar2, or an arm that takes them) and
 * tanh(q_dot / eps_c) for the stages. */
static inline FJ_ALWAYS_INLINE void FJ_VN(fj_start_deriv)(const FJ_VT(fj_plant_coeffs) *p,
                                                          const FJ_VT(fj_arm_ctx) *arm, const FJ_V *x, FJ_V *sq,
                                                          FJ_V *cq, FJ_V *th, FJ_V *dx, const int n,
                                                          const int planar2) {
    if (planar2) {
        FJ_VN(fj_sincos_rr)(x[0], &sq[0], &cq[0]);
        FJ_VN(fj_sincos_rr)(x[1], &sq[1], &cq[1]);
        th[0] = FJ_VN(fj_tanh_sat)(x[2] * p->inv_eps_c);
        th[1] = FJ_VN(fj_tanh_sat)(x[3] * p->inv_eps_c);
        FJ_VN(fj_mech_planar2)(p, x, sq[0], cq[0], sq[1], cq[1], th, dx);
    } else {
        FJ_VN(fj_mech_generic_pre)(p, n, x, sq, cq, th);
        FJ_VN(fj_mech_generic_cs)(p, arm, n, x, sq, cq, th, dx);
    }
}

/* The derivative at an RK4 stage point xs of the step from x: sin/cos of q at xs by the angle addition from those at
 * x (fj_sincos_near; the n-joint path only for an arm that takes them, p->cs), tanh(q_dot / eps_c) likewise
 * (fj_tanh_near); planar2 through its own equations, otherwise the arm's table entry. */
static inline FJ_ALWAYS_INLINE void FJ_VN(fj_stage_deriv)(const FJ_VT(fj_plant_coeffs) *p,
                                                          const FJ_VT(fj_arm_ctx) *arm, const FJ_V *x,
                                                          const FJ_V *sq, const FJ_V *cq, const FJ_V *th,
                                                          const FJ_V *xs, const FJ_VT(fj_elec_in) *u, FJ_V *dx,
                                                          const int n, const int planar2) {
    if (planar2) {
        FJ_V s1, c1, s2, c2;
        FJ_VN(fj_sincos_near)(x[0], sq[0], cq[0], xs[0], &s1, &c1);
        FJ_VN(fj_sincos_near)(x[1], sq[1], cq[1], xs[1], &s2, &c2);
        const FJ_V ths[2] = {FJ_VN(fj_tanh_near)(x[2] * p->inv_eps_c, th[0], xs[2] * p->inv_eps_c),
                             FJ_VN(fj_tanh_near)(x[3] * p->inv_eps_c, th[1], xs[3] * p->inv_eps_c)};
        FJ_VN(fj_mech_planar2)(p, xs, s1, c1, s2, c2, ths, dx);
    } else {
        FJ_V ss[FJ_MAX_JOINTS], cs[FJ_MAX_JOINTS], ths[FJ_MAX_JOINTS];
        for (int i = 0; i < n; ++i)
            ths[i] = FJ_VN(fj_tanh_near)(x[n + i] * p->inv_eps_c, th[i], xs[n + i] * p->inv_eps_c);
        if (p->cs)
            for (int i = 0; i < n; ++i) FJ_VN(fj_sincos_near)(x[i], sq[i], cq[i], xs[i], &ss[i], &cs[i]);
        FJ_VN(fj_mech_generic_cs)(p, arm, n, xs, ss, cs, ths, dx);
    }
    FJ_VN(fj_elec_impl)(p, n, xs, u, dx);
}
