/* Torque references tau_d(t) with three derivatives: step, sine, a uniform table, or a value set by the caller
 * between fj_step calls. The evaluation is fj_ref_eval_impl (fj_engine_impl.h), inlined into the sample loop. */
#include "fj_engine_impl.h"
#include <stdio.h>

void fj_ref_eval(const fj_ref *r, double t, fjc_ref *out) { fj_ref_eval_impl(r, t, NULL, out); }

fj_status fj_ref_check(const fj_ref *r, int j, fj_error *err) {
    char f[48];
#define RANGE_(name, ok, v, range)                                                                                \
    do {                                                                                                          \
        if (!(ok)) {                                                                                              \
            snprintf(f, sizeof f, "ref[%d].%s", j, name);                                                         \
            return fj_err_set(err, f, range, v);                                                                  \
        }                                                                                                         \
    } while (0)
    switch (r->kind) {
    case FJ_REF_TABLE:
        RANGE_("table", r->table && r->n_table >= 1, (double)r->n_table, "at least 1 row");
        RANGE_("dt", r->dt > 0.0 && isfinite(r->dt), r->dt, "a finite number > 0");
        RANGE_("t0", isfinite(r->t0), r->t0, "a finite number");
        for (int64_t i = 0; i < 4 * r->n_table; ++i)
            RANGE_("table", isfinite(r->table[i]), r->table[i], "finite values");
        break;
    case FJ_REF_STEP:
    case FJ_REF_SINE:
    case FJ_REF_EXTERNAL:
        break;
    default:
        snprintf(f, sizeof f, "ref[%d].kind", j);
        fj_err_set(err, f, NULL, r->kind);
        return FJ_EKIND;
    }
    RANGE_("a", isfinite(r->a), r->a, "a finite number");
    RANGE_("b", isfinite(r->b), r->b, "a finite number");
    RANGE_("c", isfinite(r->c), r->c, "a finite number");
    RANGE_("d", isfinite(r->d), r->d, "a finite number");
#undef RANGE_
    return FJ_OK;
}
