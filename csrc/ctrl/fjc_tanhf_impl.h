/* tanh in single precision, the library's own (internal; fjc_math_impl.h makes it FJC_TANH of the float build), so that
 * the float build computes the same bits on every target: newlib's tanhf (MCU) and glibc's (host) differ in the last
 * bit for some arguments. Float operations only, in a fixed order (compile without FMA contraction: -std=c99 or
 * -ffp-contract=off). Accuracy: within 2 ulp of glibc's tanhf over the float range (tests/test_embedded.py).
 *
 *   |x| < 2^-12:          tanh x = x (the x^3/3 term is below half an ulp)
 *   |x| < 0.625:          x + x^3 P(x^2), P the Taylor series of (tanh x - x)/x^3 to x^23 (error < 2^-26 there)
 *   0.625 <= |x| < 9:     1 - 2 / (e^(2|x|) + 1), e^y = 2^k e^r with y = k ln2 + r (ln2 in two parts), |r| <= ln2/2,
 *                         e^r by its Taylor series to r^8 (error < 2^-29); the sign of x restored
 *   |x| >= 9 (and inf):   +/-1 (1 - tanh 9 < 2^-25, below half an ulp of 1); NaN returns NaN */
#ifndef FJC_TANHF_H
#define FJC_TANHF_H

#include <stdint.h>

static inline float fjc_expf_reduced(float y) { /* e^y for 1.25 <= y < 18 */
    const float ln2_hi = 0.693145751953125f;       /* 12 significant bits: k ln2_hi is exact for |k| < 2^12 */
    const float ln2_lo = 1.428606765330187e-06f;   /* ln 2 - ln2_hi */
    const float inv_ln2 = 1.44269502162933349609f;
    const int k = (int)(y * inv_ln2 + 0.5f);
    const float kf = (float)k;
    const float r = (y - kf * ln2_hi) - kf * ln2_lo;
    /* e^r = 1 + r + r^2/2 + ... + r^8/8! (Horner) */
    float p = 2.48015873015873e-05f;               /* 1/8! */
    p = p * r + 1.98412698412698e-04f;             /* 1/7! */
    p = p * r + 1.38888888888889e-03f;             /* 1/6! */
    p = p * r + 8.33333333333333e-03f;             /* 1/5! */
    p = p * r + 4.16666666666667e-02f;             /* 1/4! */
    p = p * r + 1.66666666666667e-01f;             /* 1/3! */
    p = p * r + 0.5f;
    p = p * r + 1.0f;
    p = p * r + 1.0f;
    /* times 2^k (1 <= k <= 26: a normal float, built from its exponent bits) */
    union { uint32_t u; float f; } two_k;
    two_k.u = (uint32_t)(k + 127) << 23;
    return p * two_k.f;
}

static inline float fjc_tanhf(float x) {
    const float a = x < 0.0f ? -x : x;
    if (!(a == a)) return x; /* NaN */
    if (a < 2.44140625e-04f) return x;
    if (a < 0.625f) {
        const float z = x * x;
        /* (tanh x - x)/x^3 = sum_n c_n z^n, c_n = 2^(2n+4) (2^(2n+4) - 1) B_(2n+4) / (2n+4)!, n = 0 .. 10 */
        float p = -3.92783239e-05f;                  /* x^23 */
        p = p * z + 9.69153796e-05f;                 /* x^21 */
        p = p * z - 2.39129114e-04f;                 /* x^19 */
        p = p * z + 5.90027441e-04f;                 /* x^17 */
        p = p * z - 1.45583439e-03f;                 /* x^15 */
        p = p * z + 3.59212804e-03f;                 /* x^13 */
        p = p * z - 8.86323553e-03f;                 /* x^11 */
        p = p * z + 2.18694885e-02f;                 /* x^9 */
        p = p * z - 5.39682540e-02f;                 /* x^7 */
        p = p * z + 1.33333333e-01f;                 /* x^5 */
        p = p * z - 3.33333333e-01f;                 /* x^3 */
        return x + x * z * p;
    }
    if (a >= 9.0f) return x < 0.0f ? -1.0f : 1.0f;
    const float t = 1.0f - 2.0f / (fjc_expf_reduced(2.0f * a) + 1.0f);
    return x < 0.0f ? -t : t;
}

#endif
