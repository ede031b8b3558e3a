/* The base layer's internal helpers (not read by the Python loader): compiler attributes and the error report
 * helpers of every *_init. */
#ifndef FJ_BASE_IMPL_H
#define FJ_BASE_IMPL_H
#include "fj_base.h"

#if defined(__GNUC__)
#define FJ_ALWAYS_INLINE __attribute__((always_inline))
#define FJ_COLD __attribute__((noinline, cold))
#else
#define FJ_ALWAYS_INLINE
#define FJ_COLD
#endif

/* C99 compile-time check: a negative array size where cond is false (e.g. a plug-in's struct outgrows its storage) */
#define FJ_STATIC_ASSERT(cond, name) typedef char fj_static_assert_##name[(cond) ? 1 : -1]

/* Fill err with "<field> (must be <range>)" (just "<field>" when range is NULL) and the value; returns FJ_EARG. */
fj_status fj_err_set(fj_error *err, const char *field, const char *range, double value);

/* A named parameter for fj_bad_param: its value and whether 0 is allowed (else it must be > 0). */
typedef struct {
    const char *name;
    double v;
    int min_zero;
} fj_param_ref;
/* "<prefix>.<name> (must be a finite number > 0 | >= 0)": the first of the np named parameters out of its range
 * (for an *_init that rejected its parameters without saying which); if all are in range, just "<prefix>".
 * Returns FJ_EARG. */
fj_status fj_bad_param(fj_error *err, const char *prefix, const fj_param_ref *ps, int np);

#endif
