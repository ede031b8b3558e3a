/* Template (csrc/base/fj_inst_impl.h): the planar two-link arm's terms and forward dynamics (docs/model.md §2, paper
 * eq. 36 with erratum on c1) over the value type FJ_V. Instantiated for double by fj_planar2_impl.h and for the
 * batched lanes by the lane units of csrc/engine/lanes/. No include guard: once per instance. */

/* With s_i = sin q_i, c_i = cos q_i given:
 *   m22 = L2^2 M2,  m12 = m22 + L1 L2 M2 cos q2,  m11 = L1^2 (M1+M2) + 2 m12 - m22
 *   c1 = -L1 L2 M2 (2 q1d q2d + q2d^2) sin q2   [erratum E1 of docs/errata.md: the paper prints a minus inside]
 *   c2 =  L1 L2 M2 q1d^2 sin q2
 *   g2 =  L2 M2 g cos(q1+q2),  g1 = L1 (M1+M2) g cos q1 + g2    (cos(q1+q2) by the addition formula) */
static inline FJ_VINLINE void FJ_VN(fj_planar2_terms_cs)(const FJ_VT(fj_planar2_consts) *p, FJ_V s1, FJ_V c1, FJ_V s2,
                                                         FJ_V c2, const FJ_V *qd, FJ_V M[4], FJ_V Cqd[2], FJ_V G[2]) {
    const FJ_V c12 = c1 * c2 - s1 * s2;
    const FJ_V hc2 = p->h * c2;
    const FJ_V m12 = p->m22 + hc2;
    M[0] = p->m11_0 + 2.0 * hc2;
    M[1] = m12;
    M[2] = m12;
    M[3] = p->m22;
    Cqd[0] = -p->h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]) * s2;
    Cqd[1] = p->h * qd[0] * qd[0] * s2;
    G[1] = p->g2 * c12;
    G[0] = p->g1 * c1 + G[1];
}

/* q_ddot = M^-1 (tau - C q_dot - G - F) by the 2 x 2 inverse, friction F given. */
static inline FJ_VINLINE void FJ_VN(fj_planar2_forward_cs)(const FJ_VT(fj_planar2_consts) *p, FJ_V s1, FJ_V c1, FJ_V s2,
                                                FJ_V c2, const FJ_V *qd, const FJ_V *tau, const FJ_V *F, FJ_V *qdd) {
    FJ_V M[4], Cqd[2], G[2];
    FJ_VN(fj_planar2_terms_cs)(p, s1, c1, s2, c2, qd, M, Cqd, G);
    const FJ_V r0 = tau[0] - Cqd[0] - G[0] - F[0];
    const FJ_V r1 = tau[1] - Cqd[1] - G[1] - F[1];
    const FJ_V inv_det = 1.0 / (M[0] * M[3] - M[1] * M[2]);
    qdd[0] = (M[3] * r0 - M[1] * r1) * inv_det;
    qdd[1] = (M[0] * r1 - M[2] * r0) * inv_det;
}
