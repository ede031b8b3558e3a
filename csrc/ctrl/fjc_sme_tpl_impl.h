/* Template (fjc_inst_impl.h): the SME law of fjc_sme_step over the value type FJC_V (docs/controllers.md §4; paper
 * eq. 33-34, 39-41, appendix 1A-1M, Fig. A3; the float build's state is explained in fjc_sme.c). Instantiated for
 * fjc_real by fjc_sme.c and for the batched lanes by the drive adapter's lane pass (csrc/engine/drives/
 * fj_drive_sme.c). Calls the instance's switching law. No include guard. */
static inline FJC_VINLINE void FJC_VN(fjc_sme_law)(const FJC_VT(fjc_sme_params) *p, const FJC_VT(fjc_sme_coeffs) *c,
                                       FJC_VT(fjc_sme_state) *s, const FJC_VT(fjc_meas) *in, FJC_VT(fjc_out) *out) {
    const FJC_V e = in->ref.tau_d - in->tau;
    const FJC_V e_dot = in->ref.tau_d_dot - in->tau_dot;
    /* nu = tau_d_ddot + c1 e_dot + c0 e: desired tau_ddot (feed-forward + pole placement) */
    const FJC_V nu = in->ref.tau_d_ddot + p->c1 * e_dot + p->c0 * e;
    /* tau_f = (a_hat tau + nu) / b_hat;  tau_r = -w / b_hat */
    const FJC_V tau_f = (p->a_hat * in->tau + nu) * c->inv_b_hat;
    const FJC_V tau_r = -s->w * c->inv_b_hat;
    /* v = -M_s sign(z - tau_dot), sign(0) = -1 as in §0 */
#ifdef FJC_SINGLE_PRECISION
    const FJC_V ez = s->z + (s->tau_dot_prev - in->tau_dot); /* z - tau_dot from the float state d */
#else
    const FJC_V ez = s->z - in->tau_dot;
#endif
    const FJC_V v = FJC_VSEL(ez > FJC_R(0.0), -p->M_s, p->M_s);
    /* tau_m = tau_f + tau_r;  i_q* = clip(tau_m / k_t, -i_max, i_max) */
    FJC_V iq_ref = (tau_f + tau_r) * c->inv_k_t;
    iq_ref = FJC_VSEL(iq_ref > p->i_max, p->i_max, iq_ref);
    iq_ref = FJC_VSEL(iq_ref < -p->i_max, -p->i_max, iq_ref);
    /* §1 current loop */
    out->sigma_d = in->i_d;
    out->sigma_q = in->i_q - iq_ref;
    out->i_q_ref = iq_ref;
    out->aux = s->w;
    FJC_VN(fjc_switching_law)(out->sigma_d, out->sigma_q, in->cos_e, in->sin_e, out->s);
    /* forward Euler over T_s, after the output (explicit, no algebraic loop):
     *   z_dot = nu + b_hat tau_r + v,   mu w_dot = v - w */
#ifdef FJC_SINGLE_PRECISION
    s->z = ez + p->T_s * (nu + p->b_hat * tau_r + v); /* d_{k+1} */
    s->tau_dot_prev = in->tau_dot;
    {   /* w += (T_s/mu)(v - w), compensated (Kahan): w_lo carries what the float w could not hold */
        const FJC_V y = c->Ts_over_mu * (v - s->w) - s->w_lo;
        const FJC_V t = s->w + y;
        s->w_lo = (t - s->w) - y;
        s->w = t;
    }
#else
    s->z += p->T_s * (nu + p->b_hat * tau_r + v);
    s->w += c->Ts_over_mu * (v - s->w);
#endif
}
