/* fj_sense_now: what each drive sees at the next sample, without stepping (a Python controller's measurement). */
#include "fj_stages_impl.h"
#include <string.h>

/* The sense stage of the next sample t_k = d->k T_s, as run_loop computes it (the same inline functions on the same
 * state, so the same bits; the sensing layer caches its reading of sample k, so fj_step then sees this one). */
fj_status fj_sense_now(const fj_model *m, fj_data *d, fjc_meas *meas, int n_meas) {
    if (!m || !d || !meas) return FJ_EARG;
    if (m->magic != FJ_MAGIC || d->magic != FJ_MAGIC) return FJ_EINIT;
    if (!fj_model_sane(m, &d->err)) return FJ_EARG;
    const int n = m->n;
    if (n_meas < n) return fj_err_set(&d->err, "n_meas (must be >= the model's joints)", NULL, n_meas);
    const int fast = fj_fast_path(m);
    const double t = (double)d->k * m->T_s;
    /* under an outer loop, the references of the next sample: its update there (on a copy of its state: fj_step
     * makes the same one), else the held output. (An ideal torque source's motor side is set at the sample's start:
     * what this senses is before that.) */
    fjc_ref ext[FJ_MAX_JOINTS];
    memcpy(ext, d->ref_ext, sizeof(fjc_ref) * n);
    if (m->outer.kind != FJ_OUTER_NONE && d->k % m->outer.every == 0) {
        fj_outer_state o = d->outer;
        fj_outer_update(&m->outer, &m->plant.arm, n, t, d->x, d->x + n, &o);
        for (int j = 0; j < n; ++j) {
            ext[j].tau_d = o.tau_d[j];
            ext[j].tau_d_dot = ext[j].tau_d_ddot = ext[j].tau_d_dddot = 0.0;
        }
    }
    double sq[FJ_MAX_JOINTS], cq[FJ_MAX_JOINTS], th[FJ_MAX_JOINTS], k1[FJ_MAX_STATE];
    fj_plant_coeffs pc; /* the coefficients the sample loop takes (with a thermal network: at its temperatures) */
    fj_thermal_coeffs_now(m, d, &pc);
    if (fast) fj_start_deriv(&pc, &m->plant.arm, d->x, sq, cq, th, k1, 2, 1);
    else fj_start_deriv(&pc, &m->plant.arm, d->x, sq, cq, th, k1, n, 0);
    for (int j = 0; j < n; ++j) {
        fjc_ref ref;
        fjc_meas truth;
        fj_ref_eval_impl(&m->ref[j], t, &ext[j], &ref);
        if (fast) stage_sense(m, d, j, k1, &ref, 1, &truth, &meas[j]);
        else stage_sense(m, d, j, k1, &ref, 0, &truth, &meas[j]);
    }
    return FJ_OK;
}
