/* Planar two-link arm (docs/model.md §2, paper eq. 36 with erratum on c1), as static inline functions shared by
 * the arm table entry (fj_planar2.c) and the engine's fast path, so the equations exist once (the template
 * fj_planar2_tpl_impl.h, also instantiated for the batched lanes). Internal. */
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

#include "fj_inst_impl.h"
#include "fj_planar2_tpl_impl.h"
#endif
