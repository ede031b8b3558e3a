/* fj_step: the sample loop as named stages, sample -> compute -> hold (docs/model.md §8), RK4 with n_sub substeps.
 *
 * At t_k = k T_s:
 *   task       at the outer loop's update instants (every `outer.every` samples), the robot-level law of fj_task.h
 *              from the link's q, q_dot at t_k: every joint's tau_d, held until the next update (run_outer, between
 *              pieces of the loop; without an outer loop each joint's own reference gives its tau_d); an ideal
 *              torque source's motor side is set to its tau_d;
 * then per joint j:
 *   sense      the true signals at t_k (tau and its rates from the mechanical derivative, i_dq, theta_e) and what
 *              the drive sees of them through the sensing layer, with its reference;
 *   drive      the drive's table entry at every sample (a PWM inverter's drive at its carrier's update instants),
 *              unless the inverter's over-current protection blocks the sample (then the zero vector);
 *   inverter   the drive's command into the dq voltages held over the sample (or, for a PWM bridge with exact
 *              switching instants, its breakpoints inside the sample), the switch transitions and losses;
 *   account    the accumulators and (every record_every samples) the record row;
 * then, for the whole plant,
 *   integrate  RK4 over [t_k, t_k + T_s): one piece with the held voltages, or the pieces between the breakpoints
 *              of every exact PWM inverter, each with its leg states;
 *   thermal    with a thermal network on some motor: each network over the sample with the sample's copper loss,
 *              and R(T_w), k_t(T_m) of the next sample (fj_step_thermal.c: one sample at a time around the rest, on
 *              a copy of the model whose plant coefficients it sets).
 * The loop is one always-inlined template, compiled for the planar two-link arm's fast path (n = 2, trig and
 * friction shared between the RK4 stages) and for any arm through the arm table, each with and without split
 * samples; fj_step picks one instance per call (per piece between the outer loop's updates). */
#include "fj_stages_impl.h"
#include <stdint.h>
#include <string.h>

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
    int guard = 0; /* some inverter has a rated peak current: its protection runs (fj_inverter_guard) */
    for (int j = 0; j < n; ++j) guard |= m->inv_c[j].guard;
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
        /* the references of t_k (under an outer loop: its held output, fj_step's task stage); on the n-joint path
         * before the mechanics, for the motor side of ideal torque sources, which is set to the sample's tau_d */
        fjc_ref ref[FJ_MAX_JOINTS];
        const fjc_ref *rp[FJ_MAX_JOINTS]; /* joint j's reference: its own, or that of the joint it shares */
        if (!planar2) {
            eval_refs(m, d, t, ref_src, ref, rp, n);
            if (p->ideal_any) fj_ideal_hold(p, n, x, rp);
        }
        /* sense: the mechanics at t_k (k1's mechanical part, q_ddot for tau_ddot) */
        double sq[FJ_MAX_JOINTS], cq[FJ_MAX_JOINTS], th[FJ_MAX_JOINTS];
        fj_start_deriv(p, arm, x, sq, cq, th, k1, n, planar2);
        if (planar2) eval_refs(m, d, t, ref_src, ref, rp, n);
        double *rec_row = NULL;
        if (rec_phase == 0 && d->rec && d->rec_count < d->rec_capacity)
            rec_row = d->rec + d->rec_count * FJ_NREC * n;
        fj_fin fin = FJ_FIN_ZERO; /* 0 while the references, measurements, drive outputs are finite */
        for (int j = 0; j < n; ++j) {
            fjc_meas truth, meas;
            stage_sense(m, d, j, k1, rp[j], planar2, &truth, &meas);
            stage_drive_inverter(m, d, def[j], j, t, &truth, &meas, guard);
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
                    if (!(fj_fin_sum(fin) == 0.0)) return fj_diverged_inputs(m, d, x0, rp);
                    return fj_diverged(m, d, x0, xn);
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

/* task: the outer loop's updates, between pieces of the n-joint loop. At each update instant (every outer.every
 * samples, from t = 0) the law of fj_task.h from the link's q, q_dot at that t_k gives every joint's tau_d, held as
 * its external reference (fj_model_init set every reference to FJ_REF_EXTERNAL) until the next update; the record
 * rows written in the piece get the motion q_d of their t_k. */
static fj_status run_outer(const fj_model *m, fj_data *d, int64_t n_samples) {
    const int n = m->n;
    const int64_t every = m->outer.every;
    while (n_samples > 0) {
        const int64_t phase = d->k % every;
        if (phase == 0) {
            fj_outer_update(&m->outer, &m->plant.arm, n, (double)d->k * m->T_s, d->x, d->x + n, &d->outer);
            for (int j = 0; j < n; ++j) {
                fjc_ref *r = &d->ref_ext[j];
                r->tau_d = d->outer.tau_d[j];
                r->tau_d_dot = r->tau_d_ddot = r->tau_d_dddot = 0.0;
            }
        }
        int64_t piece = every - phase;
        if (piece > n_samples) piece = n_samples;
        const int64_t k0 = d->k, row0 = d->rec_count;
        const fj_status st = m->split ? run_split_generic(m, d, piece) : run_generic(m, d, piece);
        fj_record_motion(m, d, k0, row0);
        if (st != FJ_OK) return st;
        n_samples -= piece;
    }
    return FJ_OK;
}

/* fj_step's dispatch without the thermal stage, for fj_step_thermal.c. (fj_step keeps its own copy: calling this
 * from it changed the compiler's code of the planar loop, 11 instructions per sample more.) */
fj_status fj_run_samples(const fj_model *m, fj_data *d, int64_t n_samples) {
    if (m->outer.kind != FJ_OUTER_NONE) return run_outer(m, d, n_samples);
    const int fast = fj_fast_path(m);
    if (m->split) return fast ? run_split_planar2(m, d, n_samples) : run_split_generic(m, d, n_samples);
    return fast ? run_planar2(m, d, n_samples) : run_generic(m, d, n_samples);
}

fj_status fj_step(const fj_model *m, fj_data *d, int64_t n_samples) {
    if (!m || !d) return FJ_EARG;
    if (m->magic != FJ_MAGIC || d->magic != FJ_MAGIC) return FJ_EINIT;
    if (n_samples < 0) return fj_err_set(&d->err, "n_samples", ">= 0", (double)n_samples);
    if (!fj_model_sane(m, &d->err) || !fj_data_sane(d, &d->err)) return FJ_EARG;
    if (n_samples > INT64_MAX - d->k)
        return fj_err_set(&d->err, "n_samples", "<= INT64_MAX - k (the sample count)", (double)n_samples);
    /* a thermal network: one sample at a time, the networks between them */
    if (m->plant.c.thermal_any) return fj_run_thermal(m, d, n_samples);
    /* an outer loop: its updates between pieces of the n-joint path */
    if (m->outer.kind != FJ_OUTER_NONE) return run_outer(m, d, n_samples);
    const int fast = fj_fast_path(m);
    if (m->split) return fast ? run_split_planar2(m, d, n_samples) : run_split_generic(m, d, n_samples);
    return fast ? run_planar2(m, d, n_samples) : run_generic(m, d, n_samples);
}
