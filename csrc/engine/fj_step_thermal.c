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

void fj_thermal_begin(const fj_model *m, const double *i_d, const double *i_q, int64_t k, int64_t row0,
                      fj_thermal_sample *s) {
    s->n_on = 0;
    for (int j = 0; j < m->n; ++j)
        if (m->plant.thermal[j].kind != FJ_THERMAL_NONE) {
            s->on[s->n_on++] = j;
            s->i2[j] = i_d[j] * i_d[j] + i_q[j] * i_q[j];
        }
    s->t = (double)k * m->T_s;
    s->row0 = row0;
}

void fj_thermal_record(const fj_model *m, fj_data *d, const fj_thermal_sample *s) {
    if (d->rec_count <= s->row0) return; /* the sample wrote no row */
    const int n = m->n;
    double *r = d->rec + s->row0 * FJ_NREC * n; /* the row of t_k: the temperatures over the sample */
    for (int a = 0; a < s->n_on; ++a) {
        const int j = s->on[a];
        r[FJ_REC_T_W * n + j] = d->th[j].T_w;
        r[FJ_REC_T_H * n + j] = d->th[j].T_h;
    }
}

void fj_thermal_end(const fj_model *m, fj_data *d, const fj_thermal_sample *s, const double *i_d,
                    const double *i_q) {
    const fj_plant *pl = &m->plant;
    for (int a = 0; a < s->n_on; ++a) {
        const int j = s->on[a];
        const double q = 0.5 * (s->i2[j] + (i_d[j] * i_d[j] + i_q[j] * i_q[j]));
        fj_thermal_step(&pl->thermal[j], &m->th_c[j], pl->joint[j].R, &d->th[j], q, s->t);
    }
}

fj_status fj_run_thermal(const fj_model *m, fj_data *d, int64_t n_samples) {
    const fj_plant *pl = &m->plant;
    /* the model as it is now (a caller may have changed a parameter and called fj_model_init again), with the
     * coefficients at the temperatures the data holds */
    fj_model mt = *m;
    fj_thermal_coeffs_now(m, d, &mt.plant.c);
    for (int64_t step = 0; step < n_samples; ++step) {
        const int n = m->n;
        fj_thermal_sample s;
        fj_thermal_begin(m, d->x + 4 * n, d->x + 5 * n, d->k, d->rec_count, &s);
        const fj_status st = fj_run_samples(&mt, d, 1);
        fj_thermal_record(m, d, &s);
        if (st != FJ_OK) return st;
        fj_thermal_end(m, d, &s, d->x + 4 * n, d->x + 5 * n);
        for (int a = 0; a < s.n_on; ++a) {
            const int j = s.on[a];
            fj_plant_coeffs_thermal(pl, j, d->th[j].R, d->th[j].kappa, &mt.plant.c);
        }
    }
    return FJ_OK;
}
