/* Internal declarations of the engine's sources (not part of the public API): the drive table, the reference
 * evaluation of the hot path, and the error helpers of validation. */
#ifndef FJ_ENGINE_IMPL_H
#define FJ_ENGINE_IMPL_H
#include "fj.h"
#include "fj_plant_impl.h"

#if defined(__GNUC__)
#define FJ_ALWAYS_INLINE __attribute__((always_inline))
#else
#define FJ_ALWAYS_INLINE
#endif

/* ------------------------------------------------------------------ the drive table (fj_drives.c)
 * One entry per drive kind. A new kind is one entry: the control law in csrc/ctrl/, a params member in
 * fj_drive_params (and coeffs/state members if it has them), this entry, and its Python config class. */
typedef struct {
    const char *name;       /* the scenario's controller type: "pd", "dsmc", ... */
    int output;             /* fj_drive_output */
    int closed_loop;        /* a closed-loop torque controller (tracks tau_d; sliding-band metrics apply) */
    /* Validate m->drive[j].p (setting its T_s, if it has one, from m->T_s), derive m->drive_c[j], m->band_d[j],
     * m->band_q[j].
     * On error: FJ_EARG with err naming "drive[j].<kind>.<field> (must be <range>)". */
    fj_status (*init)(fj_model *m, int j, fj_error *err);
    /* Reset d->drive[j] from the first measurement (NULL: nothing to reset). */
    void (*reset)(const fj_model *m, fj_data *d, int j, const fjc_meas *in0);
    /* The drive at sample time t with the measurement `in` (reference included): writes d->out[j] (FJ_OUT_SWITCH:
     * its s[] are the new switch states) or, for FJ_OUT_DQ, d->u_d[j], d->u_q[j] (before the averaged inverter), or,
     * for FJ_OUT_DUTY, at its update instants d->pwm[j].duty_next (the engine then places the leg edges). */
    void (*step)(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in);
} fj_drive_def;

extern const fj_drive_def *const fj_drive_table[];
extern const int fj_drive_table_size;

static inline const fj_drive_def *fj_drive_def_of(int kind) {
    return (kind >= 0 && kind < fj_drive_table_size) ? fj_drive_table[kind] : 0;
}

/* ------------------------------------------------------------------ references (fj_ref.c) */
/* step/sine/table evaluation shared by fj_ref_eval and the sample loop; FJ_REF_EXTERNAL reads ext */
static inline void fj_ref_eval_impl(const fj_ref *r, double t, const fjc_ref *ext, fjc_ref *o) {
    switch (r->kind) {
    case FJ_REF_SINE: {
        /* tau_d = a sin(w t + c) + d, w = 2 pi b */
        const double w = 2.0 * M_PI * r->b;
        double s, c;
        fj_sincos_rr(w * t + r->c, &s, &c);
        o->tau_d = r->a * s + r->d;
        o->tau_d_dot = r->a * w * c;
        o->tau_d_ddot = -r->a * w * w * s;
        o->tau_d_dddot = -r->a * w * w * w * c;
        break;
    }
    case FJ_REF_TABLE: {
        /* row i = floor((t - t0) / dt), clamped to the table (held before the first and after the last row) */
        double u = (t - r->t0) / r->dt;
        int64_t i;
        if (!(u >= 0.0)) {
            i = 0;
            u = 0.0;
        } else if (!(u < (double)(r->n_table - 1))) {
            i = r->n_table - 1;
            u = (double)i;
        } else {
            i = (int64_t)floor(u);
        }
        const double f = u - (double)i;
        const double *a = r->table + 4 * i;
        const double *b = (i + 1 < r->n_table) ? a + 4 : a;
        o->tau_d = a[0] + f * (b[0] - a[0]);
        o->tau_d_dot = a[1] + f * (b[1] - a[1]);
        o->tau_d_ddot = a[2] + f * (b[2] - a[2]);
        o->tau_d_dddot = a[3] + f * (b[3] - a[3]);
        break;
    }
    case FJ_REF_EXTERNAL:
        if (ext) *o = *ext;
        else o->tau_d = o->tau_d_dot = o->tau_d_ddot = o->tau_d_dddot = 0.0;
        break;
    default: /* FJ_REF_STEP (impulses at the jump dropped) */
        o->tau_d = (t >= r->b) ? r->a : 0.0;
        o->tau_d_dot = o->tau_d_ddot = o->tau_d_dddot = 0.0;
        break;
    }
}

/* Validate reference j (FJ_EARG / FJ_EKIND with err naming "ref[j].<field>"). */
fj_status fj_ref_check(const fj_ref *r, int j, fj_error *err);

/* ------------------------------------------------------------------ validation helpers (fj_validate.c) */
/* "<prefix>.<name> (must be <range>)": the first of the named parameters out of its range (min_zero: 0 allowed).
 * For a drive whose *_init rejected its parameters: names the culprit. */
typedef struct {
    const char *name;
    double v;
    int min_zero;
} fj_param_ref;
fj_status fj_bad_param(fj_error *err, const char *prefix, const fj_param_ref *ps, int np);
#endif
