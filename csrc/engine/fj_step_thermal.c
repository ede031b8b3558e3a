/* The thermal stage (docs/thermal.md §3): with a thermal network on some motor, fj_step runs the samples one at a
 * time (fj_run_samples: the same loop, the same bits as one call) and advances each network over every sample
 * between them, by its exact discrete-time step with the sample's copper loss held:
 *
 *   P_k = (3/2) R(T_w(t_k)) (i^2(t_k) + i^2(t_k+1)) / 2,   i^2 = i_d^2 + i_q^2   (the trapezoid over the sample)
 *
 * then sets R(T_w(t_k+1)) and k_t(T_m(t_k+1)) into the plant's coefficients of the next sample, and the record row
 * of t_k gets T_w, T_h of t_k. The samples run on a copy of the model (on the stack, made once per call) whose
 * plant coefficients this stage keeps at the temperatures: the sample loop reads the model's coefficients as it
 * always does, so a model without a thermal network, which never comes here, runs the loop as before. */
#include "fj_stages_impl.h"

void fj_thermal_coeffs_now(const fj_model *m, const fj_data *d, fj_plant_coeffs *c) {
    *c = m->plant.c;
    if (!m->plant.c.thermal_any) return;
    for (int j = 0; j < m->n; ++j)
        if (m->plant.thermal[j].kind != FJ_THERMAL_NONE)
            fj_plant_coeffs_thermal(&m->plant, j, d->th[j].R, d->th[j].kappa, c);
}

fj_status fj_run_thermal(const fj_model *m, fj_data *d, int64_t n_samples) {
    const int n = m->n;
    const fj_plant *pl = &m->plant;
    int on[FJ_MAX_JOINTS], n_on = 0;
    for (int j = 0; j < n; ++j)
        if (pl->thermal[j].kind != FJ_THERMAL_NONE) on[n_on++] = j;
    /* the model as it is now (a caller may have changed a parameter and called fj_model_init again), with the
     * coefficients at the temperatures the data holds */
    fj_model mt = *m;
    fj_thermal_coeffs_now(m, d, &mt.plant.c);
    const double *id = d->x + 4 * n, *iq = d->x + 5 * n;
    for (int64_t step = 0; step < n_samples; ++step) {
        double i2[FJ_MAX_JOINTS];
        for (int a = 0; a < n_on; ++a) {
            const int j = on[a];
            i2[j] = id[j] * id[j] + iq[j] * iq[j];
        }
        const double t = (double)d->k * m->T_s;
        const int64_t row0 = d->rec_count;
        const fj_status st = fj_run_samples(&mt, d, 1);
        if (d->rec_count > row0) { /* the row of t_k: the temperatures over the sample */
            double *r = d->rec + row0 * FJ_NREC * n;
            for (int a = 0; a < n_on; ++a) {
                const int j = on[a];
                r[FJ_REC_T_W * n + j] = d->th[j].T_w;
                r[FJ_REC_T_H * n + j] = d->th[j].T_h;
            }
        }
        if (st != FJ_OK) return st;
        for (int a = 0; a < n_on; ++a) {
            const int j = on[a];
            const double q = 0.5 * (i2[j] + (id[j] * id[j] + iq[j] * iq[j]));
            fj_thermal_step(&pl->thermal[j], &m->th_c[j], pl->joint[j].R, &d->th[j], q, t);
            fj_plant_coeffs_thermal(pl, j, d->th[j].R, d->th[j].kappa, &mt.plant.c);
        }
    }
    return FJ_OK;
}
