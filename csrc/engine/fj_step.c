/* The sample loop: sample -> compute -> hold (docs/model.md §8) with classic RK4 and n_sub substeps per sample.
 *
 * At t_k = k T_s:
 *   1. the mechanical derivative at x(t_k) gives q_ddot, theta_ddot (needed by ideal sensing for tau_ddot);
 *   2. per joint, the true signals at t_k are formed once (tau, its rates, i_dq, theta_e and its cos/sin); the
 *      drive (its table entry) reads them through the sensing layer, with its reference, and sets the phase switch
 *      states (or dq voltages through the averaged inverter);
 *   3. the dq voltages are evaluated once from the true theta_e(t_k) and held over [t_k, t_k + T_s);
 *   4. accumulators and (every record_every samples) the record row are written;
 *   5. the electrical part completes the first RK4 stage and the plant is integrated over the sample.
 * The arm kind is dispatched once per fj_step call: the planar two-link arm has a specialized path (trig and
 * friction shared between the RK4 stages, loops of fixed length), every other arm the n-joint path. */
#include "fj_engine_impl.h"
#include "fj_integrator.h"
#include "fj_record.h"
#include <string.h>

/* The measurement joint j's drive sees at t_k: the true signals through the sensing layer. */
static inline FJ_ALWAYS_INLINE void sense(const fj_model *m, fj_data *d, int j, const fjc_meas *truth,
                                          fjc_meas *meas) {
    if (m->sensing[j].kind == FJ_SENSE_IDEAL) *meas = *truth; /* fj_sense's ideal path, without the call */
    else fj_sense(&m->sensing[j], &m->plant, j, &d->sens[j], d->k, d->x, truth, meas);
}

fj_status fj_data_reset(const fj_model *m, fj_data *d, const double *x0, int nx0) {
    if (!m || !d) return FJ_EARG;
    if (m->magic != FJ_MAGIC) {
        fj_err_set(&d->err, "model (not initialised: call fj_model_init first and check its status)", NULL, 0.0);
        return FJ_EINIT;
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
    fj_plant_consts p;
    fj_plant_consts_init(&m->plant, &p);
    double dx[FJ_MAX_STATE];
    fj_mech_at(&p, n, d->x, dx);
    for (int j = 0; j < n; ++j) fj_sensing_reset(&m->sensing[j], j, m->T_s, &d->sens[j]);
    for (int j = 0; j < n; ++j) {
        fjc_meas truth, meas;
        fj_measure_ideal_impl(&m->plant, d->x, dx, j, &truth, 1);
        fj_sense(&m->sensing[j], &m->plant, j, &d->sens[j], 0, d->x, &truth, &meas);
        const fj_drive_def *def = fj_drive_def_of(m->drive[j].kind);
        if (def->reset) def->reset(m, d, j, &meas);
        d->s[j][0] = d->s[j][1] = d->s[j][2] = 1;
    }
    d->magic = FJ_MAGIC;
    return FJ_OK;
}

/* Steps 2-4 for joint j at t_k: measurement, drive, inverter, accumulators, record row (if rec_row). */
static inline FJ_ALWAYS_INLINE void drive_joint(const fj_model *m, fj_data *d, const fj_drive_def *def, int j,
                                                const double *dx, double t, const fjc_ref *ref, double *rec_row,
                                                const int n, const int planar2) {
    const fj_joint *jp = &m->plant.joint[j];
    /* the true signals at t_k drive the plant's Park transform, the accumulators and the records; the drive
     * sees them through the sensing layer (identical under FJ_SENSE_IDEAL) */
    fjc_meas truth, meas;
    fj_measure_ideal_impl(&m->plant, d->x, dx, j, &truth, !planar2);
    sense(m, d, j, &truth, &meas);
    meas.ref = *ref;
    const int8_t s_prev0 = d->s[j][0], s_prev1 = d->s[j][1], s_prev2 = d->s[j][2];
    def->step(m, d, j, t, &meas);
    const fjc_out *out = &d->out[j];
    if (def->output == FJ_OUT_SWITCH) {
        /* switched inverter: u_k = s_k U0, Park with the true angle */
        d->s[j][0] = out->s[0];
        d->s[j][1] = out->s[1];
        d->s[j][2] = out->s[2];
        fjc_park(truth.cos_e, truth.sin_e, jp->U0 * out->s[0], jp->U0 * out->s[1], jp->U0 * out->s[2], &d->u_d[j],
                 &d->u_q[j]);
        if (d->k > 0)
            d->acc[j].n_transitions += (s_prev0 != out->s[0]) + (s_prev1 != out->s[1]) + (s_prev2 != out->s[2]);
    } else {
        /* FJ_OUT_DQ: averaged inverter, the command clipped to the voltage hexagon */
        d->acc[j].n_dq_clipped += fj_avg_inverter_cs(truth.cos_e, truth.sin_e, jp->U0, &d->u_d[j], &d->u_q[j]);
    }
    fj_account(m, d, j, t, &truth, &meas, out, rec_row, n);
}

/* The derivative at an RK4 stage point xs of the step from x. planar2: sin/cos of q at xs by the angle addition
 * from those at x (fj_sincos_near), tanh likewise; otherwise the arm's table entry. */
static inline FJ_ALWAYS_INLINE void stage_deriv(const fj_plant_consts *p, const double *x, const double sq[2],
                                                const double cq[2], const double th[2], const double *xs,
                                                const fj_elec_in *u, double *dx, const int n, const int planar2) {
    if (planar2) {
        double s1, c1, s2, c2;
        fj_sincos_near(x[0], sq[0], cq[0], xs[0], &s1, &c1);
        fj_sincos_near(x[1], sq[1], cq[1], xs[1], &s2, &c2);
        const double ths[2] = {fj_tanh_near(x[2] * p->inv_eps_c, th[0], xs[2] * p->inv_eps_c),
                               fj_tanh_near(x[3] * p->inv_eps_c, th[1], xs[3] * p->inv_eps_c)};
        fj_mech_planar2(p, xs, s1, c1, s2, c2, ths, dx);
    } else {
        fj_mech_generic(p, n, xs, dx);
    }
    fj_elec_impl(p, n, xs, u, dx);
}

/* The mechanical derivative at the start of a step; planar2 keeps sin/cos of q and tanh(q_dot / eps_c) for the
 * stages. */
static inline FJ_ALWAYS_INLINE void start_deriv(const fj_plant_consts *p, const double *x, double sq[2],
                                                double cq[2], double th[2], double *dx, const int n,
                                                const int planar2) {
    if (planar2) {
        fj_sincos_rr(x[0], &sq[0], &cq[0]);
        fj_sincos_rr(x[1], &sq[1], &cq[1]);
        th[0] = fj_tanh_sat(x[2] * p->inv_eps_c);
        th[1] = fj_tanh_sat(x[3] * p->inv_eps_c);
        fj_mech_planar2(p, x, sq[0], cq[0], sq[1], cq[1], th, dx);
    } else {
        fj_mech_generic(p, n, x, dx);
    }
}

static fj_status diverged(const fj_model *m, fj_data *d, const double *x_last, const double *x_bad) {
    memcpy(d->fail_x_prev, x_last, sizeof(double) * m->nx);
    memcpy(d->fail_x, x_bad, sizeof(double) * m->nx);
    memcpy(d->x, x_bad, sizeof(double) * m->nx);
    d->k += 1;
    d->t = (double)d->k * m->T_s;
    d->fail_t = d->t;
    d->fail_k = d->k;
    return FJ_ENONFINITE;
}

/* The sample loop, specialized by the compiler for (n = 2, planar2) and for (n at run time, any arm). */
static inline FJ_ALWAYS_INLINE fj_status run_loop(const fj_model *m, fj_data *d, int64_t n_samples, const int n,
                                                  const int planar2) {
    const int nx = (FJ_NX_PER_JOINT + FJ_NE_PER_JOINT) * n;
    const int n_phys = FJ_NX_PER_JOINT * n;
    const double T_s = m->T_s;
    const double h = T_s / m->n_sub;
    const double h2 = 0.5 * h, h6 = h / 6.0;
    fj_plant_consts p;
    fj_plant_consts_init(&m->plant, &p);
    double *x = d->x;
    double k1[FJ_MAX_STATE], k2[FJ_MAX_STATE], k3[FJ_MAX_STATE], k4[FJ_MAX_STATE], xs[FJ_MAX_STATE];
    double xn[FJ_MAX_STATE], x_prev[FJ_MAX_STATE];
    /* each joint's drive entry, once per call; joints whose reference equals an earlier joint's evaluate it once:
     * ref_src[j] is that earlier joint */
    const fj_drive_def *def[FJ_MAX_JOINTS];
    int ref_src[FJ_MAX_JOINTS];
    for (int j = 0; j < n; ++j) {
        def[j] = fj_drive_def_of(m->drive[j].kind);
        ref_src[j] = j;
        const fj_ref *r = &m->ref[j];
        if (r->kind == FJ_REF_EXTERNAL) continue;
        for (int i = 0; i < j; ++i) {
            const fj_ref *o = &m->ref[i];
            if (o->kind == r->kind && o->a == r->a && o->b == r->b && o->c == r->c && o->d == r->d &&
                o->table == r->table && o->n_table == r->n_table && o->t0 == r->t0 && o->dt == r->dt) {
                ref_src[j] = i;
                break;
            }
        }
    }
    const int64_t rec_every = m->record_every;
    int64_t rec_phase = d->k % rec_every; /* samples since the last record instant */
    if (!fj_all_finite(x, nx)) {
        d->t = (double)d->k * T_s;
        d->fail_t = d->t;
        d->fail_k = d->k;
        memcpy(d->fail_x, x, sizeof(double) * nx);
        return FJ_ENONFINITE;
    }
    for (int64_t step = 0; step < n_samples; ++step) {
        const double t = (double)d->k * T_s;
        d->t = t;
        /* 1. mechanics at t_k (k1's mechanical part) */
        double sq[2], cq[2], th[2];
        start_deriv(&p, x, sq, cq, th, k1, n, planar2);
        /* 2-4. references, drives, accumulators, record row */
        fjc_ref ref[FJ_MAX_JOINTS];
        for (int j = 0; j < n; ++j) {
            if (ref_src[j] == j) fj_ref_eval_impl(&m->ref[j], t, &d->ref_ext[j], &ref[j]);
            else ref[j] = ref[ref_src[j]];
        }
        double *rec_row = NULL;
        if (rec_phase == 0 && d->rec && d->rec_count < d->rec_capacity)
            rec_row = d->rec + d->rec_count * FJ_NREC * n;
        for (int j = 0; j < n; ++j) drive_joint(m, d, def[j], j, k1, t, &ref[j], rec_row, n, planar2);
        if (rec_row) d->rec_count++;
        if (++rec_phase == rec_every) rec_phase = 0;
        /* 5. complete k1, integrate over the sample with the voltages held */
        fj_elec_in u;
        fj_elec_in_set(&p, n, d->u_d, d->u_q, &u);
        fj_elec_impl(&p, n, x, &u, k1);
        const int n_sub = m->n_sub;
        if (n_sub > 1) memcpy(x_prev, x, sizeof(double) * nx);
        for (int sub = 0; sub < n_sub; ++sub) {
            if (sub > 0) {
                start_deriv(&p, x, sq, cq, th, k1, n, planar2);
                fj_elec_impl(&p, n, x, &u, k1);
            }
            /* stage points of the 6 n physical states only: the energy rows never enter a derivative */
            fj_axpy_to(xs, x, h2, k1, n_phys);
            stage_deriv(&p, x, sq, cq, th, xs, &u, k2, n, planar2);
            fj_axpy_to(xs, x, h2, k2, n_phys);
            stage_deriv(&p, x, sq, cq, th, xs, &u, k3, n, planar2);
            fj_axpy_to(xs, x, h, k3, n_phys);
            stage_deriv(&p, x, sq, cq, th, xs, &u, k4, n, planar2);
            fj_rk4_final(xn, x, h6, k1, k2, k3, k4, nx);
            /* stop with the first non-finite state (at fail_t) and the last finite one (at fail_t - T_s) */
            if (sub + 1 == n_sub && !fj_all_finite(xn, nx)) return diverged(m, d, n_sub > 1 ? x_prev : x, xn);
            memcpy(x, xn, sizeof(double) * nx);
        }
        d->k += 1;
    }
    d->t = (double)d->k * T_s;
    return FJ_OK;
}

static fj_status run_planar2(const fj_model *m, fj_data *d, int64_t n_samples) {
    return run_loop(m, d, n_samples, 2, 1);
}

static fj_status run_generic(const fj_model *m, fj_data *d, int64_t n_samples) {
    return run_loop(m, d, n_samples, m->n, 0);
}

fj_status fj_step(const fj_model *m, fj_data *d, int64_t n_samples) {
    if (!m || !d) return FJ_EARG;
    if (m->magic != FJ_MAGIC || d->magic != FJ_MAGIC) return FJ_EINIT;
    if (n_samples < 0) return fj_err_set(&d->err, "n_samples", ">= 0", (double)n_samples);
    if (m->plant.arm.kind == FJ_ARM_PLANAR2 && m->path == FJ_PATH_AUTO && !fj_plant_damped(&m->plant))
        return run_planar2(m, d, n_samples);
    return run_generic(m, d, n_samples);
}

fj_status fj_run(const fj_model *m, fj_data *d, int64_t n_samples) { return fj_step(m, d, n_samples); }
