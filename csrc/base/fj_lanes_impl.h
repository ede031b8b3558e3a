/* Batched lanes (internal; docs/batch.md): FJ_LANES runs computed side by side, one IEEE double of each in a vector
 * of GCC/Clang's vector extension, so that every arithmetic operation of a formula is one instruction for all lanes
 * and gives each lane the bits the scalar code gives its run. Only the lane units of csrc/engine/lanes/ (compiled
 * once per instruction set with FJ_LANES set, -ffp-contract=off: no fused multiply-add may merge two roundings)
 * include this header.
 *
 * What is here: the vector and mask types, selects and reductions; the lane instance of the formula templates
 * (fj_inst_impl.h describes the macros; FJ_VN(name) is name##_lanes); and the lane forms of the hot path's math
 * helpers of fj_math_impl.h (fj_sincos_rr_lanes, ...). Those four are a second copy of the scalar ones, on purpose:
 * the scalar helpers skip work with early returns and a jump on the quadrant, which the lanes replace by selects and
 * a per-lane call of the library where some lane needs it; one text for both would cost the scalar path its early
 * exits. tests/c/test_batch.c pins each to its scalar helper bit for bit over millions of arguments and every
 * branch. A lane that needs the library (libm's sin, cos or tanh, or the scalar helper's slow branch) gets exactly
 * that call, for that lane alone. */
#ifndef FJ_LANES_IMPL_H
#define FJ_LANES_IMPL_H
#ifndef FJ_LANES
#error "fj_lanes_impl.h: FJ_LANES (lanes per vector) must be defined by the lane unit's build"
#endif
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "fj_math_impl.h"
#include "fj_base_impl.h"
#if defined(__AVX512F__) || defined(__AVX2__) || defined(__SSE2__)
#include <immintrin.h>
#endif

/* one double per lane; the comparison of two of them (0 or all ones per lane), also used for int64 counters */
typedef double fj_vd __attribute__((vector_size(FJ_LANES * 8)));
typedef __typeof__((fj_vd){0} > (fj_vd){0}) fj_vm;
typedef uint64_t fj_vu __attribute__((vector_size(FJ_LANES * 8))); /* for bit shifts */

static inline fj_vd fj_vsplat(double a) {
    fj_vd v;
    for (int l = 0; l < FJ_LANES; ++l) v[l] = a;
    return v;
}
static inline fj_vm fj_vsplat_i(int64_t a) {
    fj_vm v;
    for (int l = 0; l < FJ_LANES; ++l) v[l] = a;
    return v;
}
/* m ? a : b per lane (bitwise: exact for every value, NaN payloads and signed zeros included) */
static inline fj_vd fj_vsel(fj_vm m, fj_vd a, fj_vd b) {
#if FJ_LANES == 8 && defined(__AVX512DQ__)
    return (fj_vd)_mm512_mask_blend_pd(_mm512_movepi64_mask((__m512i)m), (__m512d)b, (__m512d)a);
#elif FJ_LANES == 4 && defined(__AVX2__)
    return (fj_vd)_mm256_blendv_pd((__m256d)b, (__m256d)a, (__m256d)m);
#else
    return (fj_vd)((m & (fj_vm)a) | (~m & (fj_vm)b));
#endif
}
static inline fj_vm fj_vsel_i(fj_vm m, fj_vm a, fj_vm b) { return (m & a) | (~m & b); }
static inline fj_vd fj_vabs(fj_vd x) { return (fj_vd)((fj_vm)x & fj_vsplat_i(INT64_MAX)); }
/* 1 if some lane of m is set */
static inline int fj_vany(fj_vm m) {
#if FJ_LANES == 8 && defined(__AVX512F__)
    return _mm512_test_epi64_mask((__m512i)m, (__m512i)m) != 0;
#elif FJ_LANES == 4 && defined(__AVX2__)
    return !_mm256_testz_si256((__m256i)m, (__m256i)m);
#elif FJ_LANES == 2 && defined(__SSE2__)
    return _mm_movemask_pd((__m128d)m) != 0;
#else
    int64_t r = 0;
    for (int l = 0; l < FJ_LANES; ++l) r |= m[l];
    return r != 0;
#endif
}
/* the lanes of m as bits (lane l: bit l) */
static inline unsigned fj_vbits(fj_vm m) {
    unsigned r = 0;
    for (int l = 0; l < FJ_LANES; ++l) r |= (unsigned)(m[l] != 0) << l;
    return r;
}
static inline fj_vm fj_vmask_of_bits(unsigned bits) {
    fj_vm v;
    for (int l = 0; l < FJ_LANES; ++l) v[l] = (bits >> l) & 1u ? -1 : 0;
    return v;
}
/* loads and stores of FJ_LANES consecutive doubles at any alignment */
static inline fj_vd fj_vld(const double *p) {
    fj_vd v;
    memcpy(&v, p, sizeof v);
    return v;
}
static inline void fj_vst(double *p, fj_vd v) { memcpy(p, &v, sizeof v); }
/* exact conversion of integer lanes (|k| < 2^53) */
static inline fj_vd fj_vcvt(fj_vm k) { return __builtin_convertvector(k, fj_vd); }

/* ------------------------------------------------------------------ libm per lane */
static inline FJ_ALWAYS_INLINE fj_vd fj_vtanh(fj_vd x) {
    for (int l = 0; l < FJ_LANES; ++l) x[l] = tanh(x[l]);
    return x;
}
/* the library's sin/cos (fj_sincos) and tanh in the lanes of m, out of line (the rare branch of the helpers) */
static FJ_COLD void fj_vsincos_where(fj_vm m, fj_vd x, fj_vd *s, fj_vd *c) {
    for (int l = 0; l < FJ_LANES; ++l)
        if (m[l]) {
            double sl, cl;
            fj_sincos(x[l], &sl, &cl);
            (*s)[l] = sl;
            (*c)[l] = cl;
        }
}
static __attribute__((noinline)) void fj_vtanh_where(fj_vm m, fj_vd x, fj_vd *r) {
    for (int l = 0; l < FJ_LANES; ++l)
        if (m[l]) (*r)[l] = tanh(x[l]);
}

/* ------------------------------------------------------------------ the math helpers of fj_math_impl.h, lanes */
/* fj_sincos_rr: the same reduction and polynomials; the quadrant by selects; lanes with |x| >= 2^19 or non-finite x
 * take the library's sincos (fj_sincos), as the scalar helper does */
/* (out of line with AVX-512, whose long instructions make the kernel run at the speed its code is decoded, and this
 * is called at five places per sample; inline with the shorter AVX2 and SSE2 encodings, measured faster there) */
#if FJ_LANES >= 8
#define FJ_SINCOS_INLINE __attribute__((noinline))
#else
#define FJ_SINCOS_INLINE inline FJ_ALWAYS_INLINE
#endif
static FJ_SINCOS_INLINE void fj_sincos_rr_lanes(fj_vd x, fj_vd *s, fj_vd *c) {
    const double shifter = 6755399441055744.0; /* 1.5 2^52 */
    const fj_vd ks = x * 0.63661977236758134308 + shifter;
    const fj_vd kd = ks - shifter;
    const double P1 = 1.57079632673412561417e+00, P2 = 6.07710050630396597660e-11, P3 = 2.02226624879595063154e-21;
    const fj_vd r = ((x - kd * P1) - kd * P2) - kd * P3;
    const fj_vd r2 = r * r;
    const fj_vd sr = r + r * r2 * (-1.0 / 6 + r2 * (1.0 / 120 + r2 * (-1.0 / 5040 + r2 * (1.0 / 362880 + r2 * (
        -1.0 / 39916800 + r2 * (1.0 / 6227020800.0 + r2 * (-1.0 / 1307674368000.0 + r2 * (1.0 / 355687428096000.0))))))));
    const fj_vd cr = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24 + r2 * (-1.0 / 720 + r2 * (1.0 / 40320 + r2 * (
        -1.0 / 3628800 + r2 * (1.0 / 479001600 + r2 * (-1.0 / 87178291200.0 + r2 * (1.0 / 20922789888000.0))))))));
    const fj_vm big = ~(fj_vabs(x) < 524288.0);
    /* the quadrant q = k mod 4: the lowest bits of ks = 1.5 2^52 + k, whose significand holds 2^51 + k (k an integer
     * below 2^19 where it is used; elsewhere the lane is replaced below), the same as (long long)kd & 3;
     * q = 0: (sr, cr), 1: (cr, -sr), 2: (-sr, -cr), 3: (-cr, sr), i.e. swapped for odd q, sin negated for q & 2 and
     * cos for (q + 1) & 2 (a negation flips the sign bit only, as the scalar helper's) */
    const fj_vm q = (fj_vm)ks & 3;
    const fj_vm odd = (q & 1) != 0;
    const fj_vm sign_s = (fj_vm)(((fj_vu)q & 2u) << 62), sign_c = (fj_vm)((((fj_vu)q + 1u) & 2u) << 62);
    *s = (fj_vd)((fj_vm)fj_vsel(odd, cr, sr) ^ sign_s);
    *c = (fj_vd)((fj_vm)fj_vsel(odd, sr, cr) ^ sign_c);
    if (__builtin_expect(fj_vany(big), 0)) fj_vsincos_where(big, x, s, c);
}

/* fj_sincos_near: the angle addition where |x1 - x0| <= 1e-4, fj_sincos_rr elsewhere */
static inline FJ_ALWAYS_INLINE void fj_sincos_near_lanes(fj_vd x0, fj_vd s0, fj_vd c0, fj_vd x1, fj_vd *s, fj_vd *c) {
    const fj_vd dx = x1 - x0;
    const fj_vm near = fj_vabs(dx) <= 1e-4;
    const fj_vd d2 = dx * dx;
    const fj_vd sd = dx - dx * (d2 * (1.0 / 6.0));
    const fj_vd cd_m1 = -0.5 * d2;
    *s = s0 + (s0 * cd_m1 + c0 * sd);
    *c = c0 + (c0 * cd_m1 - s0 * sd);
    if (__builtin_expect(fj_vany(~near), 0)) {
        fj_vd sf, cf;
        fj_sincos_rr_lanes(x1, &sf, &cf);
        *s = fj_vsel(near, *s, sf);
        *c = fj_vsel(near, *c, cf);
    }
}

/* fj_tanh_sat: +-1 beyond +-19.5, the library's tanh in between */
static inline FJ_ALWAYS_INLINE fj_vd fj_tanh_sat_lanes(fj_vd x) {
    const fj_vm hi = x > 19.5, lo = x < -19.5;
    const fj_vm mid = ~(hi | lo);
    fj_vd t = fj_vsel(hi, fj_vsplat(1.0), fj_vsplat(-1.0));
    if (fj_vany(mid)) fj_vtanh_where(mid, x, &t);
    return t;
}

/* fj_tanh_near: +-1 beyond +-19.5, the addition formula where |x1 - x0| <= 0.02, the library's tanh elsewhere */
static inline FJ_ALWAYS_INLINE fj_vd fj_tanh_near_lanes(fj_vd x0, fj_vd t0, fj_vd x1) {
    const fj_vm hi = x1 > 19.5, lo = x1 < -19.5;
    const fj_vm sat = hi | lo;
    const fj_vd one = fj_vsel(hi, fj_vsplat(1.0), fj_vsplat(-1.0));
    if (!fj_vany(~sat)) return one; /* every lane saturated (a moving arm): the scalar helper's early return */
    const fj_vd b = x1 - x0;
    const fj_vm far = ~(fj_vabs(b) <= 0.02) & ~sat;
    const fj_vd b2 = b * b;
    const fj_vd tb = b + b * b2 * (-1.0 / 3 + b2 * (2.0 / 15 + b2 * (-17.0 / 315 + b2 * (62.0 / 2835))));
    fj_vd r = (t0 + tb) / (1.0 + t0 * tb);
    if (__builtin_expect(fj_vany(far), 0)) fj_vtanh_where(far, x1, &r);
    return fj_vsel(sat, one, r);
}

#endif

/* select the lane instance of the templates */
#include "fj_lanes_inst_impl.h"
