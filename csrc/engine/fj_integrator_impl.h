/* Fixed-step integration helpers of the sample loop (classic RK4), internal. The plant exposes its derivative;
 * these combine stages. */
#ifndef FJ_INTEGRATOR_H
#define FJ_INTEGRATOR_H
#include <string.h>
#include "fj_plant_impl.h"

/* 1 if every entry is finite: x - x is 0 for finite entries and NaN for NaN or Inf, and NaN survives the sum. */
static inline int fj_all_finite(const double *x, int nx) {
    double s = 0.0;
    for (int i = 0; i < nx; ++i) s += x[i] - x[i];
    return s == 0.0;
}

/* The same, starting the sum from s0 (0 when the caller's own checks passed, NaN otherwise). */
static inline int fj_all_finite_from(double s0, const double *x, int nx) {
    double s = s0;
    for (int i = 0; i < nx; ++i) s += x[i] - x[i];
    return s == 0.0;
}

/* RK4 combinations over the state, y = x + a k and the final x + (h/6)(k1 + 2 k2 + 2 k3 + k4), two entries at a
 * time with GCC/Clang vector types where available (SSE2 on x86-64): element by element the same IEEE operations in
 * the same order as the scalar loops, so the results are identical; the scalar loop is the fallback. n_el is even. */
#if defined(__GNUC__)
typedef double fj_v2d __attribute__((vector_size(16)));
static inline fj_v2d fj_ld2(const double *p) { fj_v2d v; memcpy(&v, p, sizeof v); return v; }
static inline void fj_st2(double *p, fj_v2d v) { memcpy(p, &v, sizeof v); }
static inline void fj_axpy_to(double *y, const double *x, double a, const double *k, int n_el) {
    const fj_v2d av = {a, a};
    for (int i = 0; i < n_el; i += 2) fj_st2(y + i, fj_ld2(x + i) + av * fj_ld2(k + i));
}
static inline void fj_rk4_final(double *y, const double *x, double h6, const double *k1, const double *k2,
                                const double *k3, const double *k4, int n_el) {
    const fj_v2d hv = {h6, h6}, two = {2.0, 2.0};
    for (int i = 0; i < n_el; i += 2)
        fj_st2(y + i, fj_ld2(x + i) + hv * (((fj_ld2(k1 + i) + two * fj_ld2(k2 + i)) + two * fj_ld2(k3 + i)) +
                                             fj_ld2(k4 + i)));
}
#else
static inline void fj_axpy_to(double *y, const double *x, double a, const double *k, int n_el) {
    for (int i = 0; i < n_el; ++i) y[i] = x[i] + a * k[i];
}
static inline void fj_rk4_final(double *y, const double *x, double h6, const double *k1, const double *k2,
                                const double *k3, const double *k4, int n_el) {
    for (int i = 0; i < n_el; ++i) y[i] = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}
#endif

/* ------------------------------------------------------------------ the plant's derivative at the RK4 stages */
/* The mechanical derivative at the start of a step; keeps sin/cos of q (planar2, or an arm that takes them) and
 * tanh(q_dot / eps_c) for the stages. */
static inline FJ_ALWAYS_INLINE void fj_start_deriv(const fj_plant_coeffs *p, const fj_arm *arm, const double *x,
                                                double *sq, double *cq, double *th, double *dx, const int n,
                                                const int planar2) {
    if (planar2) {
        fj_sincos_rr(x[0], &sq[0], &cq[0]);
        fj_sincos_rr(x[1], &sq[1], &cq[1]);
        th[0] = fj_tanh_sat(x[2] * p->inv_eps_c);
        th[1] = fj_tanh_sat(x[3] * p->inv_eps_c);
        fj_mech_planar2(p, x, sq[0], cq[0], sq[1], cq[1], th, dx);
    } else {
        fj_mech_generic_pre(p, n, x, sq, cq, th);
        fj_mech_generic_cs(p, arm, n, x, sq, cq, th, dx);
    }
}

/* The derivative at an RK4 stage point xs of the step from x: sin/cos of q at xs by the angle addition from those at
 * x (fj_sincos_near; the n-joint path only for an arm that takes them, p->cs), tanh(q_dot / eps_c) likewise
 * (fj_tanh_near); planar2 through its own equations, otherwise the arm's table entry. */
static inline FJ_ALWAYS_INLINE void fj_stage_deriv(const fj_plant_coeffs *p, const fj_arm *arm, const double *x,
                                                const double *sq, const double *cq, const double *th,
                                                const double *xs, const fj_elec_in *u, double *dx, const int n,
                                                const int planar2) {
    if (planar2) {
        double s1, c1, s2, c2;
        fj_sincos_near(x[0], sq[0], cq[0], xs[0], &s1, &c1);
        fj_sincos_near(x[1], sq[1], cq[1], xs[1], &s2, &c2);
        const double ths[2] = {fj_tanh_near(x[2] * p->inv_eps_c, th[0], xs[2] * p->inv_eps_c),
                               fj_tanh_near(x[3] * p->inv_eps_c, th[1], xs[3] * p->inv_eps_c)};
        fj_mech_planar2(p, xs, s1, c1, s2, c2, ths, dx);
    } else {
        double ss[FJ_MAX_JOINTS], cs[FJ_MAX_JOINTS], ths[FJ_MAX_JOINTS];
        for (int i = 0; i < n; ++i)
            ths[i] = fj_tanh_near(x[n + i] * p->inv_eps_c, th[i], xs[n + i] * p->inv_eps_c);
        if (p->cs)
            for (int i = 0; i < n; ++i) fj_sincos_near(x[i], sq[i], cq[i], xs[i], &ss[i], &cs[i]);
        fj_mech_generic_cs(p, arm, n, xs, ss, cs, ths, dx);
    }
    fj_elec_impl(p, n, xs, u, dx);
}
#endif
