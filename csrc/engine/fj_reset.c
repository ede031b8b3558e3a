/* fj_data_reset: the data of a run at its initial state: the state x0, the sensing layer, each joint's inverter and
 * drive reset from the first measurement, the accumulators zeroed (the record buffer kept). */
#include "fj_engine_impl.h"
#include <stdio.h>
#include <string.h>

fj_status fj_data_reset(const fj_model *m, fj_data *d, const double *x0, int nx0) {
    if (!m || !d) return FJ_EARG;
    if (m->magic != FJ_MAGIC) {
        fj_err_set(&d->err, "model (not initialised: call fj_model_init first and check its status)", NULL, 0.0);
        return FJ_EINIT;
    }
    if (!fj_model_sane(m, &d->err)) {
        d->magic = 0;
        return FJ_EARG;
    }
    const int n = m->n;
    double *rec = d->rec;
    const int64_t cap = d->rec_capacity;
    memset(d, 0, sizeof *d);
    d->rec = rec;
    d->rec_capacity = cap;
    if (!x0 || nx0 != FJ_NX_PER_JOINT * n) return fj_err_set(&d->err, "x0 length (must be 6 n)", NULL, nx0);
    for (int i = 0; i < nx0; ++i) {
        if (!isfinite(x0[i])) {
            char f[48];
            snprintf(f, sizeof f, "x0[%d]", i);
            return fj_err_set(&d->err, f, "finite", x0[i]);
        }
        d->x[i] = x0[i];
    }
    /* the outer loop's first output (its update of t = 0), the references of t = 0 the drives reset with, and the
     * motor side of ideal torque sources (theta = q + tau_d / k) */
    fjc_ref ref0[FJ_MAX_JOINTS];
    double tau0[FJ_MAX_JOINTS];
    if (m->outer.kind != FJ_OUTER_NONE) {
        fj_outer_update(&m->outer, &m->plant.arm, n, 0.0, d->x, d->x + n, &d->outer);
        d->outer.n_updates = 0; /* fj_step makes the update of t = 0 again, from the same state */
    }
    for (int j = 0; j < n; ++j) {
        if (m->outer.kind != FJ_OUTER_NONE) {
            ref0[j].tau_d = d->outer.tau_d[j];
            ref0[j].tau_d_dot = ref0[j].tau_d_ddot = ref0[j].tau_d_dddot = 0.0;
            d->ref_ext[j] = ref0[j];
        } else {
            fj_ref_eval_impl(&m->ref[j], 0.0, &d->ref_ext[j], &ref0[j]);
        }
        tau0[j] = ref0[j].tau_d;
    }
    if (m->plant.c.ideal_any) fj_plant_ideal_hold(&m->plant.c, n, d->x, tau0);
    /* each motor's thermal network at its initial temperatures, and the plant's coefficients there */
    for (int j = 0; j < n; ++j) fj_thermal_reset(&m->plant.thermal[j], m->plant.joint[j].R, &d->th[j]);
    fj_plant_coeffs pc;
    fj_thermal_coeffs_now(m, d, &pc);
    double dx[FJ_MAX_STATE];
    fj_mech_at_c(&m->plant, &pc, d->x, dx);
    for (int j = 0; j < n; ++j) fj_sensing_reset(&m->sensing[j], j, m->T_s, &d->sens[j]);
    for (int j = 0; j < n; ++j) {
        fjc_meas truth, meas;
        fj_measure_ideal_impl(&m->plant, d->x, dx, j, &truth, 1);
        fj_sense(&m->sensing[j], &m->plant, j, &d->sens[j], 0, d->x, &truth, &meas);
        meas.ref = ref0[j];
        fj_inverter_reset(&m->inv_c[j], &d->inv[j]);
        const fj_drive_def *def = fj_drive_def_of(m->drive[j].kind);
        fj_cmd *cmd = &d->cmd[j];
        cmd->duty[0] = cmd->duty[1] = cmd->duty[2] = 0.5;
        if (def->reset) def->reset(&m->drive[j].p, &m->drive_c[j], &d->drive[j], &meas, cmd);
        if (def->output == FJ_OUT_DUTY) fj_inverter_set_duties(&d->inv[j], cmd->duty);
    }
    d->magic = FJ_MAGIC;
    return FJ_OK;
}

