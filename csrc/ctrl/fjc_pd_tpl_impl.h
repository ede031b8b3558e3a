/* Template (fjc_inst_impl.h): the PD law of fjc_pd_step over the value type FJC_V (docs/controllers.md §1-2; paper
 * eq. 8, Fig. A1). Instantiated for fjc_real by fjc_pd.c and for the batched lanes by the drive adapter's lane pass
 * (csrc/engine/drives/fj_drive_pd.c). Calls the instance's switching law. No include guard. */
static inline FJC_VINLINE void FJC_VN(fjc_pd_law)(const FJC_VT(fjc_pd_params) *p, const FJC_VT(fjc_pd_coeffs) *c,
                                      FJC_VT(fjc_pd_state) *s, const FJC_VT(fjc_meas) *in, FJC_VT(fjc_out) *out) {
    /* e = tau_d - tau, e_dot = tau_d_dot - tau_dot */
    const FJC_V e = in->ref.tau_d - in->tau;
    const FJC_V e_dot = in->ref.tau_d_dot - in->tau_dot;
    /* v = k_p e + k_d e_dot   [erratum E4, docs/errata.md: the paper's eq. 8 has the opposite sign] */
    const FJC_V v = p->k_p * e + p->k_d * e_dot;
    /* i_q* = i_max tanh(v / i_max): continuous saturation */
    const FJC_V iq_ref = p->i_max * FJC_VTANH(v * c->inv_i_max);
    /* §1 current loop: sigma_d = i_d - 0, sigma_q = i_q - i_q* */
    out->sigma_d = in->i_d;
    out->sigma_q = in->i_q - iq_ref;
    out->i_q_ref = iq_ref;
    out->aux = FJC_VC(FJC_R(0.0));
    FJC_VN(fjc_switching_law)(out->sigma_d, out->sigma_q, in->cos_e, in->sin_e, out->s);
    s->i_q_ref = iq_ref;
}
