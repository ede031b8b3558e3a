/* The error report of the simulator's *_init functions: the field, the allowed range and the value given. */
#include "fj_base_impl.h"
#include <math.h>
#include <stdio.h>

fj_status fj_err_set(fj_error *err, const char *field, const char *range, double value) {
    if (range) snprintf(err->field, sizeof err->field, "%s (must be %s)", field, range);
    else snprintf(err->field, sizeof err->field, "%s", field);
    err->value = value;
    return FJ_EARG;
}

fj_status fj_bad_param(fj_error *err, const char *prefix, const fj_param_ref *ps, int np) {
    char f[64];
    for (int k = 0; k < np; ++k) {
        const int ok = isfinite(ps[k].v) && (ps[k].min_zero ? ps[k].v >= 0.0 : ps[k].v > 0.0);
        if (!ok) {
            snprintf(f, sizeof f, "%s.%s", prefix, ps[k].name);
            return fj_err_set(err, f, ps[k].min_zero ? "a finite number >= 0" : "a finite number > 0", ps[k].v);
        }
    }
    return fj_err_set(err, prefix, NULL, 0.0);
}
