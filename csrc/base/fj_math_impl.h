/* Numerical helpers of the simulator's hot path (internal, not part of the public API): sin/cos with a cheap
 * argument reduction, sin/cos and tanh of an argument close to one already evaluated. IEEE arithmetic only (no
 * -ffast-math: the engine detects divergence through NaN/Inf propagation). */
#ifndef FJ_MATH_H
#define FJ_MATH_H
#include <math.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* the library's sin and cos of x */
static inline void fj_sincos(double x, double *s, double *c) {
#if defined(__GNUC__) && !defined(__STRICT_ANSI__)
    __builtin_sincos(x, s, c);
#else
    *s = sin(x);
    *c = cos(x);
#endif
}

/* sin and cos of x for the hot path: Cody-Waite reduction by pi/2 and Taylor polynomials on [-pi/4, pi/4].
 *   k = nearest integer to x 2/pi,  r = x - k pi/2   (pi/2 = P1 + P2 + P3, P1 and P2 with 33 significant bits, so
 *   k P1 and k P2 are exact for |k| < 2^20),
 *   sin r = r - r^3/3! + ... + r^17/17!,  cos r = 1 - r^2/2! + ... + r^16/16!   (truncation below 1e-17 relative),
 *   (sin x, cos x) = (sin r, cos r) rotated by the quadrant k mod 4.
 * Accurate to about 1 ulp (tests/test_golden.py checks it against numpy over 1e6 arguments); |x| >= 2^19 and
 * non-finite x take the library's sincos. The rounding-based nearest integer (x + 1.5 2^52 - 1.5 2^52) needs IEEE
 * round-to-nearest, which the core requires anyway (no -ffast-math). */
static inline void fj_sincos_rr(double x, double *s, double *c) {
    if (!(fabs(x) < 524288.0)) {
        fj_sincos(x, s, c);
        return;
    }
    const double shifter = 6755399441055744.0; /* 1.5 2^52 */
    const double kd = (x * 0.63661977236758134308 + shifter) - shifter;
    const double P1 = 1.57079632673412561417e+00, P2 = 6.07710050630396597660e-11, P3 = 2.02226624879595063154e-21;
    const double r = ((x - kd * P1) - kd * P2) - kd * P3;
    const double r2 = r * r;
    const double sr = r + r * r2 * (-1.0 / 6 + r2 * (1.0 / 120 + r2 * (-1.0 / 5040 + r2 * (1.0 / 362880 + r2 * (
        -1.0 / 39916800 + r2 * (1.0 / 6227020800.0 + r2 * (-1.0 / 1307674368000.0 + r2 * (1.0 / 355687428096000.0))))))));
    const double cr = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24 + r2 * (-1.0 / 720 + r2 * (1.0 / 40320 + r2 * (
        -1.0 / 3628800 + r2 * (1.0 / 479001600 + r2 * (-1.0 / 87178291200.0 + r2 * (1.0 / 20922789888000.0))))))));
    const int q = (int)((long long)kd & 3);
    switch (q) {
    case 0: *s = sr; *c = cr; break;
    case 1: *s = cr; *c = -sr; break;
    case 2: *s = -sr; *c = -cr; break;
    default: *s = -cr; *c = sr; break;
    }
}

/* sin/cos of an angle x1 close to x0 from s0 = sin x0, c0 = cos x0, by the angle addition with dx = x1 - x0 (the
 * increments of an angle within one RK4 step: |q_dot| h/2 ~ 1e-6 rad). For |dx| <= 1e-4 rad the truncated series
 *   sin dx = dx - dx^3/6,  cos dx - 1 = -dx^2/2
 * are exact to rounding (next terms dx^5/120 and dx^4/24: relatively below 1e-17), so the result is within a few
 * ulp of the library's; larger increments take the full sincos. */
static inline void fj_sincos_near(double x0, double s0, double c0, double x1, double *s, double *c) {
    const double dx = x1 - x0;
    if (fabs(dx) <= 1e-4) {
        const double d2 = dx * dx;
        const double sd = dx - dx * (d2 * (1.0 / 6.0));
        const double cd_m1 = -0.5 * d2;
        *s = s0 + (s0 * cd_m1 + c0 * sd); /* sin(x0 + dx) = s0 + s0 (cos dx - 1) + c0 sin dx */
        *c = c0 + (c0 * cd_m1 - s0 * sd); /* cos(x0 + dx) = c0 + c0 (cos dx - 1) - s0 sin dx */
    } else {
        fj_sincos_rr(x1, s, c);
    }
}

/* tanh(x) with the library call skipped where the result rounds to +/-1 anyway (|x| > 19.5: 1 - tanh x < 2^-55). */
static inline double fj_tanh_sat(double x) {
    return (x > 19.5) ? 1.0 : (x < -19.5) ? -1.0 : tanh(x);
}

/* tanh(x1) from t0 = tanh(x0) for x1 close to x0 (the friction argument within one RK4 step), by the addition
 * formula tanh(x0 + b) = (t0 + tanh b) / (1 + t0 tanh b) with b = x1 - x0 and, for |b| <= 0.02,
 *   tanh b = b - b^3/3 + 2 b^5/15 - 17 b^7/315 + 62 b^9/2835   (next term 1382 b^11/155925: below 1e-19 relative).
 * Larger increments take fj_tanh_sat. */
static inline double fj_tanh_near(double x0, double t0, double x1) {
    if (x1 > 19.5) return 1.0;
    if (x1 < -19.5) return -1.0;
    const double b = x1 - x0;
    if (!(fabs(b) <= 0.02)) return tanh(x1);
    const double b2 = b * b;
    const double tb = b + b * b2 * (-1.0 / 3 + b2 * (2.0 / 15 + b2 * (-17.0 / 315 + b2 * (62.0 / 2835))));
    return (t0 + tb) / (1.0 + t0 * tb);
}

#endif
