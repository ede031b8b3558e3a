/* Precision-generic math for the controller library: FJC_R(1.5) is 1.5 in the double build and 1.5f in the float
 * build (-DFJC_SINGLE_PRECISION), FJC_SIN(x) is sin or sinf, and so on; FJC_TANH of the float build is the library's
 * own fjc_tanhf (newlib's and glibc's tanhf differ in the last bit; the double build keeps libm's tanh, which the
 * simulator's results depend on). Not read by the Python loader. */
#ifndef FJC_MATH_H
#define FJC_MATH_H

#include <math.h>
#include "fjc.h"

#ifdef FJC_SINGLE_PRECISION
#include "fjc_tanhf_impl.h"
#define FJC_R(x) (x##f)
#define FJC_SIN(x) sinf(x)
#define FJC_COS(x) cosf(x)
#define FJC_TANH(x) fjc_tanhf(x) /* the library's own (fjc_tanhf_impl.h): the same bits on every target */
#define FJC_FABS(x) fabsf(x)
#define FJC_POW(x, y) powf(x, y)
#define FJC_SQRT(x) sqrtf(x)
#define FJC_FLOOR(x) floorf(x)
#define FJC_EXP(x) expf(x)
#define FJC_EPS 1.1920928955078125e-07f
#define FJC_INF HUGE_VALF
#else
#define FJC_R(x) (x)
#define FJC_SIN(x) sin(x)
#define FJC_COS(x) cos(x)
#define FJC_TANH(x) tanh(x)
#define FJC_FABS(x) fabs(x)
#define FJC_POW(x, y) pow(x, y)
#define FJC_SQRT(x) sqrt(x)
#define FJC_FLOOR(x) floor(x)
#define FJC_EXP(x) exp(x)
#define FJC_EPS 2.220446049250313e-16
#define FJC_INF HUGE_VAL
#endif

/* x finite and > 0 (resp. >= 0): the range checks of every *_init. NaN fails both comparisons. */
#define FJC_POS(x) ((x) > FJC_R(0.0) && (x) < FJC_INF)
#define FJC_NONNEG(x) ((x) >= FJC_R(0.0) && (x) < FJC_INF)

#endif
