/* Template (fjc_inst_impl.h): the DSMC law of fjc_dsmc_step over the value type FJC_V (docs/controllers.md §3;
 * paper eq. 15, 30-32, Fig. A2). Instantiated for fjc_real by fjc_dsmc.c and for the batched lanes by the drive
 * adapter's lane pass (csrc/engine/drives/fj_drive_dsmc.c). Calls the instance's switching law. No include guard.
 *   sigma_q = s_tau = (tau_ddot - tau_d_ddot) + c1 (tau_dot - tau_d_dot) + c0 (tau - tau_d)
 *   sigma_d = s_d   = kappa (i_d - 0)
 * [erratum E5, docs/errata.md: the paper's eq. 15 and 30 are inconsistent with its eq. 16-19; this s_tau is the
 * consistent one.] */
static inline FJC_VINLINE void FJC_VN(fjc_dsmc_law)(const FJC_VT(fjc_dsmc_coeffs) *c, FJC_VT(fjc_dsmc_state) *s,
                                        const FJC_VT(fjc_meas) *in, FJC_VT(fjc_out) *out) {
    const FJC_V s_tau = (in->tau_ddot - in->ref.tau_d_ddot) + c->c1 * (in->tau_dot - in->ref.tau_d_dot) +
                        c->c0 * (in->tau - in->ref.tau_d);
    out->sigma_d = c->kappa * in->i_d;
    out->sigma_q = s_tau;
    out->i_q_ref = FJC_VC(FJC_R(0.0));
    out->aux = FJC_VC(FJC_R(0.0));
    FJC_VN(fjc_switching_law)(out->sigma_d, out->sigma_q, in->cos_e, in->sin_e, out->s);
    s->sigma_q = s_tau;
}
