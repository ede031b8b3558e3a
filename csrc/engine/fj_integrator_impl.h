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

/* The RK4 combinations, element by element (written once: these expressions are also the batched lanes', whose
 * elements are vectors of lanes; the order of the operations is what makes both give the same bits):
 *   stage point  y = x + a k,   step  y = x + (h/6)(((k1 + 2 k2) + 2 k3) + k4) */
#define FJ_RK4_STAGE(x, a, k) ((x) + (a) * (k))
#define FJ_RK4_SUM(x, h6, k1, k2, k3, k4) ((x) + (h6) * ((((k1) + 2.0 * (k2)) + 2.0 * (k3)) + (k4)))

/* The combinations over the state, two entries at a time with GCC/Clang vector types where available (SSE2 on
 * x86-64): element by element the same IEEE operations in the same order as the scalar loops, so the results are
 * identical; the scalar loop is the fallback. n_el is even. */
#if defined(__GNUC__)
typedef double fj_v2d __attribute__((vector_size(16)));
static inline fj_v2d fj_ld2(const double *p) { fj_v2d v; memcpy(&v, p, sizeof v); return v; }
static inline void fj_st2(double *p, fj_v2d v) { memcpy(p, &v, sizeof v); }
static inline void fj_axpy_to(double *y, const double *x, double a, const double *k, int n_el) {
    const fj_v2d av = {a, a};
    for (int i = 0; i < n_el; i += 2) fj_st2(y + i, FJ_RK4_STAGE(fj_ld2(x + i), av, fj_ld2(k + i)));
}
static inline void fj_rk4_final(double *y, const double *x, double h6, const double *k1, const double *k2,
                                const double *k3, const double *k4, int n_el) {
    const fj_v2d hv = {h6, h6};
    for (int i = 0; i < n_el; i += 2)
        fj_st2(y + i, FJ_RK4_SUM(fj_ld2(x + i), hv, fj_ld2(k1 + i), fj_ld2(k2 + i), fj_ld2(k3 + i), fj_ld2(k4 + i)));
}
#else
static inline void fj_axpy_to(double *y, const double *x, double a, const double *k, int n_el) {
    for (int i = 0; i < n_el; ++i) y[i] = FJ_RK4_STAGE(x[i], a, k[i]);
}
static inline void fj_rk4_final(double *y, const double *x, double h6, const double *k1, const double *k2,
                                const double *k3, const double *k4, int n_el) {
    for (int i = 0; i < n_el; ++i) y[i] = FJ_RK4_SUM(x[i], h6, k1[i], k2[i], k3[i], k4[i]);
}
#endif

/* ------------------------------------------------------------------ the plant's derivative at the RK4 stages
 * (the template fj_deriv_tpl_impl.h: fj_start_deriv, fj_stage_deriv; also instantiated for the batched lanes) */
#include "fj_inst_impl.h"
#include "fj_deriv_tpl_impl.h"
#endif
