/* Planar two-link arm (docs/model.md §2, paper eq. 36 with erratum on c1), as static inline functions shared by
 * the arm table entry (fj_planar2.c) and the engine's fast path, so the equations exist once. Internal. */
#ifndef FJ_PLANAR2_H
#define FJ_PLANAR2_H
#include "fj_dyn.h"

/* fj_planar2_consts (fj_dyn.h): h = L1 L2 M2, m22 = L2^2 M2, m11_0 = L1^2 (M1 + M2) + m22 (so
 * m11 = m11_0 + 2 h cos q2), g1 = L1 (M1 + M2) g, g2 = L2 M2 g */
static inline void fj_planar2_consts_init(const fj_arm *a, fj_planar2_consts *c) {
    c->h = a->L1 * a->L2 * a->M2;
    c->m22 = a->L2 * a->L2 * a->M2;
    c->m11_0 = a->L1 * a->L1 * (a->M1 + a->M2) + c->m22;
    c->g1 = a->L1 * (a->M1 + a->M2) * a->g;
    c->g2 = a->L2 * a->M2 * a->g;
}

/* With s_i = sin q_i, c_i = cos q_i given:
 *   m22 = L2^2 M2,  m12 = m22 + L1 L2 M2 cos q2,  m11 = L1^2 (M1+M2) + 2 m12 - m22
 *   c1 = -L1 L2 M2 (2 q1d q2d + q2d^2) sin q2   [erratum E1 of docs/errata.md: the paper prints a minus inside]
 *   c2 =  L1 L2 M2 q1d^2 sin q2
 *   g2 =  L2 M2 g cos(q1+q2),  g1 = L1 (M1+M2) g cos q1 + g2    (cos(q1+q2) by the addition formula) */
static inline void fj_planar2_terms_cs(const fj_planar2_consts *p, double s1, double c1, double s2, double c2,
                                       const double *qd, double M[4], double Cqd[2], double G[2]) {
    const double c12 = c1 * c2 - s1 * s2;
    const double hc2 = p->h * c2;
    const double m12 = p->m22 + hc2;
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
static inline void fj_planar2_forward_cs(const fj_planar2_consts *p, double s1, double c1, double s2, double c2,
                                         const double *qd, const double *tau, const double *F, double *qdd) {
    double M[4], Cqd[2], G[2];
    fj_planar2_terms_cs(p, s1, c1, s2, c2, qd, M, Cqd, G);
    const double r0 = tau[0] - Cqd[0] - G[0] - F[0];
    const double r1 = tau[1] - Cqd[1] - G[1] - F[1];
    const double inv_det = 1.0 / (M[0] * M[3] - M[1] * M[2]);
    qdd[0] = (M[3] * r0 - M[1] * r1) * inv_det;
    qdd[1] = (M[0] * r1 - M[2] * r0) * inv_det;
}
#endif
