/* fj_step: the sample loop as named stages, sample -> compute -> hold (docs/model.md §8), RK4 with n_sub substeps.
 *
 * At t_k = k T_s, per joint j:
 *   sense      the true signals at t_k (tau and its rates from the mechanical derivative, i_dq, theta_e) and what
 *              the drive sees of them through the sensing layer, with its reference;
 *   drive      the drive's table entry at every sample (a PWM inverter's drive at its carrier's update instants);
 *   inverter   the drive's command into the dq voltages held over the sample (or, for a PWM bridge with exact
 *              switching instants, its breakpoints inside the sample), the switch transitions and losses;
 *   account    the accumulators and (every record_every samples) the record row;
 * then, for the whole plant,
 *   integrate  RK4 over [t_k, t_k + T_s): one piece with the held voltages, or the pieces between the breakpoints
 *              of every exact PWM inverter, each with its leg states.
 * The loop is one always-inlined template, compiled for the planar two-link arm's fast path (n = 2, trig and
 * friction shared between the RK4 stages) and for any arm through the arm table, each with and without split
 * samples; fj_step picks one instance per call. */
#include "fj_engine_impl.h"
#include "fj_integrator_impl.h"
#include "fj_record_impl.h"
#include "fj_batch_impl.h"
#include <string.h>

/* ------------------------------------------------------------------ the stages of one joint at t_k */
/* sense: the true signals at t_k drive the plant's Park transform, the accumulators and the records; the drive sees
 * them through the sensing layer (identical under FJ_SENSE_IDEAL), with its reference */
static inline FJ_ALWAYS_INLINE void stage_sense(const fj_model *m, fj_data *d, int j, const double *dx,
                                                const fjc_ref *ref, const int planar2, fjc_meas *truth,
                                                fjc_meas *meas) {
    fj_measure_ideal_impl(&m->plant, d->x, dx, j, truth, !planar2);
    if (m->sensing[j].kind == FJ_SENSE_IDEAL) *meas = *truth; /* fj_sense's ideal path, without the call */
    else fj_sense(&m->sensing[j], &m->plant, j, &d->sens[j], d->k, d->x, truth, meas);
    meas->ref = *ref;
}

/* drive and inverter: the drive's update (every sample; a PWM inverter's at its update instants, where its duties
 * are taken), then the inverter's sample: the held (or mean) dq voltages, transitions, clipping and losses */
static inline FJ_ALWAYS_INLINE void stage_drive_inverter(const fj_model *m, fj_data *d, const fj_drive_def *def,
                                                         int j, double t, const fjc_meas *truth,
                                                         const fjc_meas *meas) {
    const fj_inverter *ip = &m->plant.inverter[j];
    const fj_inverter_coeffs *ic = &m->inv_c[j];
    fj_inverter_state *is = &d->inv[j];
    fj_accum *a = &d->acc[j];
    fj_cmd *cmd = &d->cmd[j];
    fj_inverter_out o;
    switch (ic->kind) {
    case FJ_INV_SWITCHED:
        def->step(&m->drive[j].p, &m->drive_c[j], &d->drive[j], t, meas, &d->out[j], cmd);
        fj_inverter_switched(ip, ic, is, d->k, d->out[j].s, truth->cos_e, truth->sin_e, truth->i_d, truth->i_q,
                             m->T_s, &d->u_d[j], &d->u_q[j], &o);
        break;
    case FJ_INV_AVERAGED:
        def->step(&m->drive[j].p, &m->drive_c[j], &d->drive[j], t, meas, &d->out[j], cmd);
        fj_inverter_averaged(ip, ic, is, cmd->u_d, cmd->u_q, truth->cos_e, truth->sin_e, truth->i_d, truth->i_q,
                             m->T_s, &d->u_d[j], &d->u_q[j], &o);
        a->n_dq_clipped += o.clipped;
        break;
    default: { /* FJ_INV_PWM, FJ_INV_PWM_AVERAGED */
        const int update = fj_inverter_begin(ic, is, d->k);
        if (update) {
            def->step(&m->drive[j].p, &m->drive_c[j], &d->drive[j], t, meas, &d->out[j], cmd);
            a->n_dq_clipped += cmd->clipped;
        }
        fj_inverter_pwm(ip, ic, is, d->k, update, cmd->duty, truth->cos_e, truth->sin_e, truth->i_d, truth->i_q,
                        m->T_s, &d->u_d[j], &d->u_q[j], &o);
        break;
    }
    }
    a->n_transitions += o.n_tr;
    if (ic->loss_on) {
        a->e_inv += o.e_loss;
        a->e_inv_sw += o.e_sw;
    }
}

/* ------------------------------------------------------------------ failures (off the hot path) */
static FJ_COLD fj_status diverged(const fj_model *m, fj_data *d, const double *x_last, const double *x_bad) {
    memcpy(d->fail_x_prev, x_last, sizeof(double) * m->nx);
    memcpy(d->fail_x, x_bad, sizeof(double) * m->nx);
    memcpy(d->x, x_bad, sizeof(double) * m->nx);
    d->fail_src = FJ_FAIL_STATE;
    d->k += 1;
    d->t = (double)d->k * m->T_s;
    d->fail_t = d->t;
    d->fail_k = d->k;
    return FJ_ENONFINITE;
}

static int finite_n(const double *v, int nv) {
    for (int i = 0; i < nv; ++i)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* The reference, measurement or drive output of sample k (the state x at t_k still finite) was not finite: stop at
 * t_k with that state (fail_x = fail_x_prev = x). fail_src names the first of them that was not finite, the
 * measurement read again (the sensing layer caches the reading of sample k, so no new noise is drawn). */
static FJ_COLD fj_status diverged_inputs(const fj_model *m, fj_data *d, const double *x,
                                        const fjc_ref *const *ref) {
    const int n = m->n;
    int src = FJ_FAIL_OUT;
    double dx[FJ_MAX_STATE];
    fj_mech_at(&m->plant, x, dx);
    for (int j = 0; j < n && src == FJ_FAIL_OUT; ++j) {
        const double r[4] = {ref[j]->tau_d, ref[j]->tau_d_dot, ref[j]->tau_d_ddot, ref[j]->tau_d_dddot};
        if (!finite_n(r, 4)) src = FJ_FAIL_REF;
    }
    for (int j = 0; j < n && src == FJ_FAIL_OUT; ++j) {
        fjc_meas truth, meas;
        fj_measure_ideal_impl(&m->plant, x, dx, j, &truth, 1);
        fj_sense(&m->sensing[j], &m->plant, j, &d->sens[j], d->k, x, &truth, &meas);
        const double v[8] = {meas.tau, meas.tau_dot, meas.tau_ddot, meas.i_d, meas.i_q, meas.theta_e, meas.cos_e,
                             meas.sin_e};
        if (!finite_n(v, 8)) src = FJ_FAIL_MEAS;
    }
    d->fail_src = src;
    memcpy(d->fail_x_prev, x, sizeof(double) * m->nx);
    memcpy(d->fail_x, x, sizeof(double) * m->nx);
    if (x != d->x) memcpy(d->x, x, sizeof(double) * m->nx);
    d->t = (double)d->k * m->T_s;
    d->fail_t = d->t;
    d->fail_k = d->k;
    return FJ_ENONFINITE;
}

/* ------------------------------------------------------------------ the sample loop */
static inline FJ_ALWAYS_INLINE fj_status run_loop(const fj_model *m, fj_data *d, int64_t n_samples, const int n,
                                                  const int planar2, const int split) {
    const int nx = (FJ_NX_PER_JOINT + FJ_NE_PER_JOINT) * n;
    const int n_phys = FJ_NX_PER_JOINT * n;
    const double T_s = m->T_s;
    const int n_sub = m->n_sub;
    const fj_plant_coeffs *p = &m->plant.c;
    const fj_arm *arm = &m->plant.arm;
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
        d->fail_src = FJ_FAIL_STATE;
        memcpy(d->fail_x, x, sizeof(double) * nx);
        return FJ_ENONFINITE;
    }
    for (int64_t step = 0; step < n_samples; ++step) {
        const double t = (double)d->k * T_s;
        d->t = t;
        /* sense: the mechanics at t_k (k1's mechanical part, q_ddot for tau_ddot) and the references */
        double sq[FJ_MAX_JOINTS], cq[FJ_MAX_JOINTS], th[FJ_MAX_JOINTS];
        fj_start_deriv(p, arm, x, sq, cq, th, k1, n, planar2);
        fjc_ref ref[FJ_MAX_JOINTS];
        const fjc_ref *rp[FJ_MAX_JOINTS]; /* joint j's reference: its own, or that of the joint it shares */
        for (int j = 0; j < n; ++j) {
            if (ref_src[j] == j) fj_ref_eval_impl(&m->ref[j], t, &d->ref_ext[j], &ref[j]);
            rp[j] = &ref[ref_src[j]];
        }
        double *rec_row = NULL;
        if (rec_phase == 0 && d->rec && d->rec_count < d->rec_capacity)
            rec_row = d->rec + d->rec_count * FJ_NREC * n;
        fj_fin fin = FJ_FIN_ZERO; /* 0 while the references, measurements, drive outputs are finite */
        for (int j = 0; j < n; ++j) {
            fjc_meas truth, meas;
            stage_sense(m, d, j, k1, rp[j], planar2, &truth, &meas);
            stage_drive_inverter(m, d, def[j], j, t, &truth, &meas);
            /* account */
            fj_account(m, d, j, t, &truth, &meas, &d->out[j], rec_row, n);
            fj_finite_terms(&meas, &d->out[j], &fin);
        }
        if (rec_row) d->rec_count++;
        if (++rec_phase == rec_every) rec_phase = 0;
        /* integrate: the pieces of the sample (its end T_s, after the sorted breakpoints of the exact PWM
         * inverters), n_sub RK4 steps each with the voltages of the piece (the held ones, or the leg states at the
         * piece's midpoint); the first step reuses k1's mechanical part */
        double bp[FJ_MAX_JOINTS * 16 + 1], u_d[FJ_MAX_JOINTS], u_q[FJ_MAX_JOINTS];
        int nb = 0;
        if (split) {
            for (int j = 0; j < n; ++j)
                if (m->inv_c[j].kind == FJ_INV_PWM)
                    for (int i = 0; i < d->inv[j].n_bp; ++i) bp[nb++] = d->inv[j].bp[i];
            fj_sort_small(bp, nb);
            memcpy(u_d, d->u_d, sizeof(double) * n);
            memcpy(u_q, d->u_q, sizeof(double) * n);
        }
        bp[nb++] = T_s;
        if (split || n_sub > 1) memcpy(x_prev, x, sizeof(double) * nx);
        int first = 1;
        double a = 0.0;
        for (int i = 0; i < nb; ++i) {
            const double b = bp[i];
            if (!(b > a)) continue;
            if (split)
                for (int j = 0; j < n; ++j)
                    if (m->inv_c[j].kind == FJ_INV_PWM)
                        fj_inverter_voltage_at(&m->plant.inverter[j], &m->inv_c[j], &d->inv[j], d->k, T_s,
                                               0.5 * (a + b), &u_d[j], &u_q[j]);
            fj_elec_in u;
            fj_elec_in_set(p, n, split ? u_d : d->u_d, split ? u_q : d->u_q, &u);
            const double h = (b - a) / n_sub, h2 = 0.5 * h, h6 = h / 6.0;
            for (int sub = 0; sub < n_sub; ++sub) {
                if (!first) fj_start_deriv(p, arm, x, sq, cq, th, k1, n, planar2);
                first = 0;
                fj_elec_impl(p, n, x, &u, k1);
                /* stage points of the 6 n physical states only: the energy rows never enter a derivative */
                fj_axpy_to(xs, x, h2, k1, n_phys);
                fj_stage_deriv(p, arm, x, sq, cq, th, xs, &u, k2, n, planar2);
                fj_axpy_to(xs, x, h2, k2, n_phys);
                fj_stage_deriv(p, arm, x, sq, cq, th, xs, &u, k3, n, planar2);
                fj_axpy_to(xs, x, h, k3, n_phys);
                fj_stage_deriv(p, arm, x, sq, cq, th, xs, &u, k4, n, planar2);
                fj_rk4_final(xn, x, h6, k1, k2, k3, k4, nx);
                /* at the sample's last step: stop with the first non-finite state (at fail_t) and the last finite
                 * one (at fail_t - T_s), or at t_k when this sample's references, measurements or drive outputs
                 * were not (checked in the same sum) */
                if (i + 1 == nb && sub + 1 == n_sub && !fj_all_finite_from(fj_fin_sum(fin), xn, nx)) {
                    const double *x0 = (split || n_sub > 1) ? x_prev : x;
                    if (!(fj_fin_sum(fin) == 0.0)) return diverged_inputs(m, d, x0, rp);
                    return diverged(m, d, x0, xn);
                }
                memcpy(x, xn, sizeof(double) * nx);
            }
            a = b;
        }
        d->k += 1;
    }
    d->t = (double)d->k * T_s;
    return FJ_OK;
}

static fj_status run_planar2(const fj_model *m, fj_data *d, int64_t n_samples) {
    return run_loop(m, d, n_samples, 2, 1, 0);
}
static fj_status run_generic(const fj_model *m, fj_data *d, int64_t n_samples) {
    return run_loop(m, d, n_samples, m->n, 0, 0);
}
static fj_status run_split_planar2(const fj_model *m, fj_data *d, int64_t n_samples) {
    return run_loop(m, d, n_samples, 2, 1, 1);
}
static fj_status run_split_generic(const fj_model *m, fj_data *d, int64_t n_samples) {
    return run_loop(m, d, n_samples, m->n, 0, 1);
}

fj_status fj_step(const fj_model *m, fj_data *d, int64_t n_samples) {
    if (!m || !d) return FJ_EARG;
    if (m->magic != FJ_MAGIC || d->magic != FJ_MAGIC) return FJ_EINIT;
    if (n_samples < 0) return fj_err_set(&d->err, "n_samples", ">= 0", (double)n_samples);
    if (!fj_model_sane(m, &d->err)) return FJ_EARG;
    /* the planar fast path: the planar two-link arm with undamped joints, unless the n-joint path is asked for */
    const int fast = m->plant.arm.kind == FJ_ARM_PLANAR2 && m->path == FJ_PATH_AUTO && !m->plant.c.damped;
    if (m->split) return fast ? run_split_planar2(m, d, n_samples) : run_split_generic(m, d, n_samples);
    return fast ? run_planar2(m, d, n_samples) : run_generic(m, d, n_samples);
}

/* ------------------------------------------------------------------ for the batched lanes (fj_batch_impl.h) */
fj_status fj_step_diverged(const fj_model *m, fj_data *d, const double *x_last, const double *x_bad) {
    return diverged(m, d, x_last, x_bad);
}
fj_status fj_step_diverged_inputs(const fj_model *m, fj_data *d, const double *x, const fjc_ref *const *ref) {
    return diverged_inputs(m, d, x, ref);
}
