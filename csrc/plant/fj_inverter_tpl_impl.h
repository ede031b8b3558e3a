/* Template (csrc/base/fj_inst_impl.h): the arithmetic of one joint's inverter over a sample (docs/model.md §5,
 * docs/drives.md §3), over the value type FJ_V: device losses, phase currents and their peak, the averaged inverter's
 * hexagon. Instantiated for double by fj_inverter_impl.h and for the batched lanes by the lane units of
 * csrc/engine/lanes/. Needs the instance's fjc_transform_tpl_impl.h. No include guard. */

/* conduction power of a leg carrying i [W] */
static inline FJ_VINLINE FJ_V FJ_VN(fj_inv_cond)(const FJ_VT(fj_inverter_loss) *l, FJ_V i) {
    const FJ_V a = FJ_VABS(i);
    return (l->V0 + l->r_on * a) * a;
}
/* energy of one transition of a leg carrying i at DC-link voltage U_dc [J] */
static inline FJ_VINLINE FJ_V FJ_VN(fj_inv_sw)(const FJ_VT(fj_inverter_loss) *l, FJ_V U_dc, FJ_V i) {
    return FJ_VSEL(l->E_sw > 0.0, l->E_sw * (U_dc / l->U_ref) * (FJ_VABS(i) / l->I_ref), FJ_VC(0.0));
}

/* phase currents i_k = i_d cos theta_k - i_q sin theta_k at the true angle (c, s = cos, sin theta_e) */
static inline FJ_VINLINE void FJ_VN(fj_phase_currents)(FJ_V c, FJ_V s, FJ_V i_d, FJ_V i_q, FJ_V ip[3]) {
    FJ_V ia, ib;
    FJ_VN(fjc_inv_park)(c, s, i_d, i_q, &ia, &ib);
    FJ_VN(fjc_inv_clarke)(ia, ib, ip);
}

/* the largest phase current magnitude max_k |i_k| at the true angle: what the over-current protection compares
 * with the rated peak (fj_inverter_guard) */
static inline FJ_VINLINE FJ_V FJ_VN(fj_phase_peak)(FJ_V c, FJ_V s, FJ_V i_d, FJ_V i_q) {
    FJ_V ip[3];
    FJ_VN(fj_phase_currents)(c, s, i_d, i_q, ip);
    FJ_V m = FJ_VABS(ip[0]);
    m = FJ_VSEL(FJ_VABS(ip[1]) > m, FJ_VABS(ip[1]), m);
    m = FJ_VSEL(FJ_VABS(ip[2]) > m, FJ_VABS(ip[2]), m);
    return m;
}

/* Loss energy of one sample: conduction at the currents of t_k held over T_s, plus E_sw per leg transition
 * (n_tr[k] of them, at the current of t_k); e_loss [J], its switching part e_sw [J] and the mean power p_loss [W]. */
static inline FJ_VINLINE void FJ_VN(fj_inverter_loss_sample)(const FJ_VT(fj_inverter_loss) *l, FJ_V U_dc,
                                                             const FJ_V ip[3], const FJ_V n_tr[3], FJ_V T_s,
                                                             FJ_V *p_loss, FJ_V *e_loss, FJ_V *e_sw) {
    FJ_V pc = FJ_VC(0.0), esw = FJ_VC(0.0);
    for (int k = 0; k < 3; ++k) {
        pc += FJ_VN(fj_inv_cond)(l, ip[k]);
        esw += n_tr[k] * FJ_VN(fj_inv_sw)(l, U_dc, ip[k]);
    }
    const FJ_V e = pc * T_s + esw;
    *p_loss = e / T_s;
    *e_loss = e;
    *e_sw = esw;
}

/* Averaged inverter (docs/model.md §5): the switched inverter's six active vectors span a hexagon in the
 * alpha-beta plane with vertices of radius (4/3) U0 at angles j pi/3 (phase 1 along alpha). A commanded (u_d, u_q)
 * outside it is scaled radially onto its boundary. Hexagon: |u . n_j| <= (4/3) U0 cos(pi/6) for the edge normals
 * n_j at pi/6 + j pi/3. c, s: cos/sin of theta_e. Returns whether it clipped. */
static inline FJ_VINLINE FJ_VB FJ_VN(fj_avg_inverter_cs)(FJ_V c, FJ_V s, FJ_V U0, FJ_V *u_d, FJ_V *u_q) {
    FJ_V ua, ub;
    FJ_VN(fjc_inv_park)(c, s, *u_d, *u_q, &ua, &ub);
    const FJ_V lim = (4.0 / 3.0) * U0 * FJC_SQRT3_2;
    /* edge normals at 30, 90, 150 degrees (the other three are their negatives) */
    const FJ_V p1 = FJ_VABS(FJC_SQRT3_2 * ua + 0.5 * ub);
    const FJ_V p2 = FJ_VABS(ub);
    const FJ_V p3 = FJ_VABS(-FJC_SQRT3_2 * ua + 0.5 * ub);
    FJ_V pmax = FJ_VSEL(p1 > p2, p1, p2);
    pmax = FJ_VSEL(pmax > p3, pmax, p3);
    const FJ_VB clip = FJ_VNOT(pmax <= lim);
    FJ_VWHERE(clip, *u_d, *u_d * (lim / pmax));
    FJ_VWHERE(clip, *u_q, *u_q * (lim / pmax));
    return clip;
}
