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
        RANGE_("n_table", r->n_table <= FJ_TABLE_MAX_ROWS, (double)r->n_table,
               "at most FJ_TABLE_MAX_ROWS (2^40) rows");
        RANGE_("dt", r->dt > 0.0 && isfinite(r->dt), r->dt, "a finite number > 0");
        RANGE_("t0", isfinite(r->t0), r->t0, "a finite number");
        for (int64_t i = 0; i < 4 * r->n_table; ++i)
            RANGE_("table", isfinite(r->table[i]), r->table[i], "finite values");
        for (int64_t i = 0; i < r->n_table; ++i)
            RANGE_("table", fabs(r->table[4 * i]) <= FJ_REF_MAX, r->table[4 * i], "values within +/- 1e6 N m");
        break;
    case FJ_REF_STEP:
        RANGE_("a", fabs(r->a) <= FJ_REF_MAX, r->a, "-1e6 .. 1e6 N m");
        break;
    case FJ_REF_SINE:
        /* bounded so that a w^3 and the metrics stay far from overflow (docs/scenario.md) */
        RANGE_("a", fabs(r->a) <= FJ_REF_MAX, r->a, "-1e6 .. 1e6 N m");
        RANGE_("b", r->b >= 0.0 && r->b <= FJ_REF_MAX, r->b, "0 .. 1e6 Hz");
        RANGE_("c", fabs(r->c) <= FJ_REF_MAX, r->c, "-1e6 .. 1e6 rad");
        RANGE_("d", fabs(r->d) <= FJ_REF_MAX, r->d, "-1e6 .. 1e6 N m");
        break;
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
