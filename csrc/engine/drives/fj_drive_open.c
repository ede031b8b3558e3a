/* Drive kinds "open_switch" and "open_dq": open-loop tables of switch states or dq voltages (a test bench without
 * a controller; docs/scenario.md). One file for the two: they share the table and its cursor. */
#include "fj_drive_impl.h"
#include "fj_drive_open.h"

#ifndef FJC_SINGLE_PRECISION
FJ_DRIVE_FITS(fj_open_params, fj_drive_params);
FJ_DRIVE_FITS(int64_t, fj_drive_state);

static fj_status init(void *params, void *coeffs, const fj_drive_env *env, double *band_d, double *band_q,
                      fj_error *err) {
    (void)coeffs;
    const fj_open_params *p = params;
    char f[48];
    snprintf(f, sizeof f, "ctrl[%d].table", env->j);
    if (!p->table || p->n_table < 1) return fj_err_set(err, f, "at least 1 row", (double)p->n_table);
    if (p->n_table > FJ_TABLE_MAX_ROWS)
        return fj_err_set(err, f, "at most FJ_TABLE_MAX_ROWS (2^40) rows", (double)p->n_table);
    for (int64_t r = 0; r < 4 * p->n_table; ++r)
        if (!isfinite(p->table[r])) return fj_err_set(err, f, "finite values", p->table[r]);
    snprintf(f, sizeof f, "ctrl[%d].table times", env->j);
    for (int64_t r = 1; r < p->n_table; ++r)
        if (!(p->table[4 * r] >= p->table[4 * (r - 1)])) return fj_err_set(err, f, "ascending", p->table[4 * r]);
    *band_d = *band_q = INFINITY;
    return FJ_OK;
}
static void reset(const void *p, const void *c, void *s, const fjc_meas *in0, fj_cmd *cmd) {
    (void)p, (void)c, (void)in0, (void)cmd;
    *(int64_t *)s = 0;
}
/* the row holding at t (last row with t_i <= t; the first row before it); the cursor is the drive's state */
static const double *table_row(const fj_open_params *p, int64_t *cursor, double t) {
    int64_t i = *cursor;
    while (i + 1 < p->n_table && p->table[4 * (i + 1)] <= t) ++i;
    *cursor = i;
    return p->table + 4 * i;
}
static void quiet(fjc_out *o) { o->sigma_d = o->sigma_q = o->i_q_ref = o->aux = 0.0; }

/* open_switch: s_k = +1 where the row's value is > 0, else -1 */
static void switch_step(const void *params, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out,
                        fj_cmd *cmd) {
    (void)c, (void)in, (void)cmd;
    const double *row = table_row(params, s, t);
    for (int k = 0; k < 3; ++k) out->s[k] = (int8_t)(row[1 + k] > 0.0 ? 1 : -1);
    quiet(out);
}
FJ_DRIVE(open_switch) = {"open_switch", FJ_OUT_SWITCH, 0, 0, "fj_open_params", NULL, init, reset, switch_step};

/* open_dq: (u_d, u_q) linearly interpolated between rows, held outside the table */
static void dq_step(const void *params, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out,
                    fj_cmd *cmd) {
    (void)c, (void)in;
    const fj_open_params *p = params;
    int64_t *cursor = s;
    const double *row = table_row(p, cursor, t);
    double ud = row[1], uq = row[2];
    if (*cursor + 1 < p->n_table && t >= row[0] && row[4] > row[0]) {
        const double *nx = row + 4;
        const double f = (t - row[0]) / (nx[0] - row[0]);
        ud += f * (nx[1] - row[1]);
        uq += f * (nx[2] - row[2]);
    }
    cmd->u_d = ud;
    cmd->u_q = uq;
    out->s[0] = out->s[1] = out->s[2] = 0;
    quiet(out);
}
FJ_DRIVE(open_dq) = {"open_dq", FJ_OUT_DQ, 0, 0, "fj_open_params", NULL, init, reset, dq_step};
#endif
