/* The sample loop: sample -> compute -> hold (docs/model.md §8) with classic RK4 and n_sub substeps per sample.
 *
 * At t_k = k T_s:
 *   1. the mechanical derivative at x(t_k) gives q_ddot, theta_ddot (needed by ideal sensing for tau_ddot);
 *   2. per joint, the true signals at t_k are formed once (tau, its rates, i_dq, theta_e and its cos/sin); the
 *      drive (its table entry) reads them through the sensing layer, with its reference, and sets the phase switch
 *      states (or dq voltages through the averaged inverter);
 *   3. the dq voltages are evaluated once from the true theta_e(t_k) and held over [t_k, t_k + T_s);
 *   4. accumulators and (every record_every samples) the record row are written;
 *   5. the electrical part completes the first RK4 stage and the plant is integrated over the sample
 *      (5'. with a PWM drive in the exact mode, docs/drives.md §1: the sample is split at the switching instants and
 *      each piece integrated, pwm_hold; these models run their own instance of the loop, run_pwm_*).
 * The arm kind is dispatched once per fj_step call: the planar two-link arm has a specialized path (trig and
 * friction shared between the RK4 stages, loops of fixed length), every other arm the n-joint path. */
#include "fj_engine_impl.h"
#include "fj_integrator.h"
#include "fj_record.h"
#include "fj_inverter_impl.h"
#include <string.h>

/* The measurement joint j's drive sees at t_k: the true signals through the sensing layer. */
static inline FJ_ALWAYS_INLINE void sense(const fj_model *m, fj_data *d, int j, const fjc_meas *truth,
                                          fjc_meas *meas) {
    if (m->sensing[j].kind == FJ_SENSE_IDEAL) *meas = *truth; /* fj_sense's ideal path, without the call */
    else fj_sense(&m->sensing[j], &m->plant, j, &d->sens[j], d->k, d->x, truth, meas);
}

/* The fields of an initialised model that size the loops and index the tables, checked again by every entry point:
 * the model is the caller's struct and may have been changed after fj_model_init. 0 if one is off (err names it). */
static int model_sane(const fj_model *m, fj_error *err) {
    const char *f = NULL;
    double v = 0.0;
    if (m->n < 1 || m->n > FJ_MAX_JOINTS || m->n != m->plant.n || m->plant.arm.n != m->n)
        f = "n (changed after fj_model_init: must be plant.n = arm.n, 1 .. 8)", v = m->n;
    else if (m->nx != (FJ_NX_PER_JOINT + FJ_NE_PER_JOINT) * m->n)
        f = "nx (changed after fj_model_init: must be 8 n)", v = m->nx;
    else if (m->n_sub < 1 || m->n_sub > 1000)
        f = "n_sub (must be 1 .. 1000)", v = m->n_sub;
    else if (m->record_every < 1)
        f = "record_every (must be >= 1)", v = (double)m->record_every;
    else if (!(m->T_s > 0.0 && isfinite(m->T_s)))
        f = "T_s (must be a finite number > 0)", v = m->T_s;
    for (int j = 0; !f && j < m->n; ++j)
        if (!fj_drive_def_of(m->drive[j].kind)) f = "drive kind (changed after fj_model_init)", v = m->drive[j].kind;
    if (!f) return 1;
    fj_err_set(err, f, NULL, v);
    return 0;
}

fj_status fj_data_reset(const fj_model *m, fj_data *d, const double *x0, int nx0) {
    if (!m || !d) return FJ_EARG;
    if (m->magic != FJ_MAGIC) {
        fj_err_set(&d->err, "model (not initialised: call fj_model_init first and check its status)", NULL, 0.0);
        return FJ_EINIT;
    }
    if (!model_sane(m, &d->err)) {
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

/* ------------------------------------------------------------------ inverter losses and PWM (docs/drives.md) */
static inline int fj_loss_on(const fj_inverter_loss *l) { return l->V0 != 0.0 || l->r_on != 0.0 || l->E_sw != 0.0; }

/* phase currents i_k at t_k from the true dq currents and angle */
static inline void phase_currents(const fjc_meas *truth, double ip[3]) {
    double ia, ib;
    fjc_inv_park(truth->cos_e, truth->sin_e, truth->i_d, truth->i_q, &ia, &ib);
    fjc_inv_clarke(ia, ib, ip);
}

/* Loss energy of one sample: conduction at the currents of t_k held over T_s, plus E_sw per leg transition
 * (n_tr[k] of them, at the current of t_k). Sets d->p_inv[j], adds to the accumulators. */
static void inverter_losses(const fj_model *m, fj_data *d, int j, const double ip[3], const double n_tr[3]) {
    const fj_inverter_loss *l = &m->inverter[j];
    const double U_dc = 2.0 * m->plant.joint[j].U0;
    double pc = 0.0, esw = 0.0;
    for (int k = 0; k < 3; ++k) {
        pc += fj_inv_cond(l, ip[k]);
        esw += n_tr[k] * fj_inv_sw(l, U_dc, ip[k]);
    }
    const double e = pc * m->T_s + esw;
    d->p_inv[j] = e / m->T_s;
    d->acc[j].e_inv += e;
    d->acc[j].e_inv_sw += esw;
}

static void switch_losses(const fj_model *m, fj_data *d, int j, const fjc_meas *truth, int8_t p0, int8_t p1,
                          int8_t p2) {
    double ip[3];
    phase_currents(truth, ip);
    const fjc_out *o = &d->out[j];
    const double n_tr[3] = {d->k > 0 && p0 != o->s[0], d->k > 0 && p1 != o->s[1], d->k > 0 && p2 != o->s[2]};
    inverter_losses(m, d, j, ip, n_tr);
}

/* The leg states of PWM slot j at time tau after t_k (inside the sample). */
static inline void pwm_legs_at(const fj_model *m, const fj_data *d, int j, double tau, int8_t s[3]) {
    const fj_pwm_coeffs *pc = &m->pwm_c[j];
    const fj_pwm_data *w = &d->pwm[j];
    const int64_t n_h = pc->n_c / 2, kc = d->k % pc->n_c;
    const int h = kc >= n_h;
    const double half = (double)n_h * m->T_s;
    const double t_loc = (double)(kc - h * n_h) * m->T_s + tau;
    const double td = ((const fj_pwm *)&m->drive[j].p)->dead_time;
    for (int k = 0; k < 3; ++k)
        s[k] = fj_pwm_leg(h, w->duty[k], w->duty_prev[k], half, td, w->sign_i[k], t_loc) ? 1 : -1;
}

static void sort_small(double *a, int n) {
    for (int i = 1; i < n; ++i) {
        const double v = a[i];
        int k = i - 1;
        while (k >= 0 && a[k] > v) a[k + 1] = a[k], --k;
        a[k + 1] = v;
    }
}

/* PWM slot j at t_k, after its drive set the duties: current signs, switching instants inside the sample (exact
 * mode) or the mean leg voltages (averaged mode), the sample's mean dq voltages (held in averaged mode, recorded in
 * both), transitions and losses. */
static void pwm_sample(const fj_model *m, fj_data *d, int j, const fjc_meas *truth) {
    const fj_pwm *pw = (const fj_pwm *)&m->drive[j].p;
    const fj_pwm_coeffs *pc = &m->pwm_c[j];
    fj_pwm_data *w = &d->pwm[j];
    const double U0 = m->plant.joint[j].U0, T_s = m->T_s;
    double ip[3];
    phase_currents(truth, ip);
    for (int k = 0; k < 3; ++k) w->sign_i[k] = (int8_t)((ip[k] > 0.0) - (ip[k] < 0.0));
    w->cos_e = truth->cos_e;
    w->sin_e = truth->sin_e;
    double v[3], n_tr[3] = {0.0, 0.0, 0.0};
    fjc_out *o = &d->out[j];
    if (pw->averaged) {
        /* mean leg voltage (2 d - 1) U0 less the dead-time error sign(i) 2 U0 t_d f_pwm; 2 transitions per carrier
         * period of a leg with 0 < d < 1, counted at its start */
        const int start = d->k % pc->n_c == 0;
        for (int k = 0; k < 3; ++k) {
            const double dk = w->duty[k];
            v[k] = (2.0 * dk - 1.0) * U0 - w->sign_i[k] * 2.0 * U0 * pw->dead_time * pw->f_pwm;
            if (start && dk > 0.0 && dk < 1.0) n_tr[k] = 2.0;
            o->s[k] = (int8_t)(dk >= 0.5 ? 1 : -1);
        }
        w->n_bp = 0;
    } else {
        /* breakpoints: the edge of the gate g in this half and, with dead time, those of g(t - t_d) */
        const int64_t n_h = pc->n_c / 2, kc = d->k % pc->n_c;
        const int h = kc >= n_h;
        const double half = (double)n_h * T_s;
        const double t0 = (double)(kc - h * n_h) * T_s;
        const double td = pw->dead_time;
        int nb = 0;
        for (int k = 0; k < 3; ++k) {
            double c[4];
            int nc = 0;
            c[nc++] = fj_pwm_edge(h, w->duty[k], half);
            if (td > 0.0 && w->sign_i[k] != 0) {
                c[nc++] = fj_pwm_edge(h, w->duty[k], half) + td;
                c[nc++] = fj_pwm_edge(1 - h, w->duty_prev[k], half) - half + td;
                c[nc++] = td;
            }
            for (int i = 0; i < nc; ++i) {
                const double b = c[i] - t0;
                if (b > 0.0 && b < T_s) w->bp[nb++] = b;
            }
        }
        sort_small(w->bp, nb);
        w->n_bp = nb;
        /* walk the pieces: leg states at their midpoints, transitions, mean voltages */
        double a = 0.0;
        int8_t prev[3];
        for (int k = 0; k < 3; ++k) v[k] = 0.0;
        for (int i = 0; i <= nb; ++i) {
            const double b = i < nb ? w->bp[i] : T_s;
            if (b <= a) continue;
            int8_t s[3];
            pwm_legs_at(m, d, j, 0.5 * (a + b), s);
            for (int k = 0; k < 3; ++k) {
                if (i == 0 || a == 0.0) {
                    if (w->leg_valid && s[k] != w->leg[k]) n_tr[k] += 1.0;
                    o->s[k] = s[k];
                } else if (s[k] != prev[k]) {
                    n_tr[k] += 1.0;
                }
                prev[k] = s[k];
                v[k] += (b - a) * U0 * s[k];
            }
            a = b;
        }
        for (int k = 0; k < 3; ++k) {
            v[k] /= T_s;
            w->leg[k] = prev[k];
        }
        w->leg_valid = 1;
    }
    d->acc[j].n_transitions += (int64_t)(n_tr[0] + n_tr[1] + n_tr[2]);
    for (int k = 0; k < 3; ++k) d->v_leg[j][k] = v[k];
    fjc_park(truth->cos_e, truth->sin_e, v[0], v[1], v[2], &d->u_d[j], &d->u_q[j]);
    inverter_losses(m, d, j, ip, n_tr);
}

/* Steps 2-4 for joint j at t_k: measurement, drive, inverter, accumulators, record row (if rec_row). */
static inline FJ_ALWAYS_INLINE void drive_joint(const fj_model *m, fj_data *d, const fj_drive_def *def, int j,
                                                const double *dx, double t, const fjc_ref *ref, double *rec_row,
                                                const int n, const int planar2, fj_fin *fin) {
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
        if (fj_loss_on(&m->inverter[j])) switch_losses(m, d, j, &truth, s_prev0, s_prev1, s_prev2);
    } else if (def->output == FJ_OUT_DUTY) {
        pwm_sample(m, d, j, &truth);
    } else {
        /* FJ_OUT_DQ: averaged inverter, the command clipped to the voltage hexagon */
        d->acc[j].n_dq_clipped += fj_avg_inverter_cs(truth.cos_e, truth.sin_e, jp->U0, &d->u_d[j], &d->u_q[j]);
        if (fj_loss_on(&m->inverter[j])) {
            double ip[3];
            const double none[3] = {0.0, 0.0, 0.0};
            phase_currents(&truth, ip);
            inverter_losses(m, d, j, ip, none); /* conduction only: no switching instants */
        }
    }
    fj_account(m, d, j, t, &truth, &meas, out, rec_row, n);
    fj_finite_terms(&meas, out, fin);
}

/* The derivative at an RK4 stage point xs of the step from x: sin/cos of q at xs by the angle addition from those at
 * x (fj_sincos_near; the generic path only for an arm that takes them, p->cs), tanh(q_dot / eps_c) likewise
 * (fj_tanh_near); planar2 through its own equations, otherwise the arm's table entry. */
static inline FJ_ALWAYS_INLINE void stage_deriv(const fj_plant_consts *p, const double *x, const double *sq,
                                                const double *cq, const double *th, const double *xs,
                                                const fj_elec_in *u, double *dx, const int n, const int planar2) {
    if (planar2) {
        double s1, c1, s2, c2;
        fj_sincos_near(x[0], sq[0], cq[0], xs[0], &s1, &c1);
        fj_sincos_near(x[1], sq[1], cq[1], xs[1], &s2, &c2);
        const double ths[2] = {fj_tanh_near(x[2] * p->inv_eps_c, th[0], xs[2] * p->inv_eps_c),
                               fj_tanh_near(x[3] * p->inv_eps_c, th[1], xs[3] * p->inv_eps_c)};
        fj_mech_planar2(p, xs, s1, c1, s2, c2, ths, dx);
    } else {
        double ss[FJ_MAX_JOINTS], cs[FJ_MAX_JOINTS], ths[FJ_MAX_JOINTS];
        for (int i = 0; i < n; ++i)
            ths[i] = fj_tanh_near(x[n + i] * p->inv_eps_c, th[i], xs[n + i] * p->inv_eps_c);
        if (p->cs)
            for (int i = 0; i < n; ++i) fj_sincos_near(x[i], sq[i], cq[i], xs[i], &ss[i], &cs[i]);
        fj_mech_generic_cs(p, n, xs, ss, cs, ths, dx);
    }
    fj_elec_impl(p, n, xs, u, dx);
}

/* The mechanical derivative at the start of a step; keeps sin/cos of q (planar2, or an arm that takes them) and
 * tanh(q_dot / eps_c) for the stages. */
static inline FJ_ALWAYS_INLINE void start_deriv(const fj_plant_consts *p, const double *x, double *sq,
                                                double *cq, double *th, double *dx, const int n,
                                                const int planar2) {
    if (planar2) {
        fj_sincos_rr(x[0], &sq[0], &cq[0]);
        fj_sincos_rr(x[1], &sq[1], &cq[1]);
        th[0] = fj_tanh_sat(x[2] * p->inv_eps_c);
        th[1] = fj_tanh_sat(x[3] * p->inv_eps_c);
        fj_mech_planar2(p, x, sq[0], cq[0], sq[1], cq[1], th, dx);
    } else {
        fj_mech_generic_pre(p, n, x, sq, cq, th);
        fj_mech_generic_cs(p, n, x, sq, cq, th, dx);
    }
}

static fj_status diverged(const fj_model *m, fj_data *d, const double *x_last, const double *x_bad) {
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
 * t_k with that state (fail_x = fail_x_prev = x). Off the hot path: fail_src names the first of them that was not
 * finite, the measurement read again (the sensing layer caches the reading of sample k, so no new noise is drawn). */
static fj_status diverged_inputs(const fj_model *m, fj_data *d, const double *x, const fjc_ref *ref) {
    const int n = m->n;
    int src = FJ_FAIL_OUT;
    fj_plant_consts p;
    fj_plant_consts_init(&m->plant, &p);
    double dx[FJ_MAX_STATE];
    fj_mech_at(&p, n, x, dx);
    for (int j = 0; j < n && src == FJ_FAIL_OUT; ++j) {
        const double r[4] = {ref[j].tau_d, ref[j].tau_d_dot, ref[j].tau_d_ddot, ref[j].tau_d_dddot};
        if (!finite_n(r, 4)) src = FJ_FAIL_REF;
    }
    for (int j = 0; j < n && src == FJ_FAIL_OUT; ++j) {
        fjc_meas truth, meas;
        fj_measure_ideal_impl(&m->plant, x, dx, j, &truth, 1);
        sense(m, d, j, &truth, &meas);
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

/* The sample loop, specialized by the compiler for (n = 2, planar2) and for (n at run time, any arm). */
static fj_status pwm_hold(const fj_model *m, fj_data *d, const fj_plant_consts *p, const int n, const int planar2);

static inline FJ_ALWAYS_INLINE fj_status run_loop(const fj_model *m, fj_data *d, int64_t n_samples, const int n,
                                                  const int planar2, const int pwm) {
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
        d->fail_src = FJ_FAIL_STATE;
        memcpy(d->fail_x, x, sizeof(double) * nx);
        return FJ_ENONFINITE;
    }
    for (int64_t step = 0; step < n_samples; ++step) {
        const double t = (double)d->k * T_s;
        d->t = t;
        /* 1. mechanics at t_k (k1's mechanical part) */
        double sq[FJ_MAX_JOINTS], cq[FJ_MAX_JOINTS], th[FJ_MAX_JOINTS];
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
        fj_fin fin = FJ_FIN_ZERO; /* 0 while the references, measurements, drive outputs are finite */
        for (int j = 0; j < n; ++j) drive_joint(m, d, def[j], j, k1, t, &ref[j], rec_row, n, planar2, &fin);
        if (rec_row) d->rec_count++;
        if (++rec_phase == rec_every) rec_phase = 0;
        /* 5'. PWM slots in the exact mode: the sample split at the switching instants */
        if (pwm) {
            if (!(fj_fin_sum(fin) == 0.0)) return diverged_inputs(m, d, x, ref);
            const fj_status st = pwm_hold(m, d, &p, n, planar2);
            if (st != FJ_OK) return st;
            d->k += 1;
            continue;
        }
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
            /* stop with the first non-finite state (at fail_t) and the last finite one (at fail_t - T_s), or at t_k
             * when this sample's references, measurements or drive outputs were not (checked in the same sum) */
            if (sub + 1 == n_sub && !fj_all_finite_from(fj_fin_sum(fin), xn, nx)) {
                if (!(fj_fin_sum(fin) == 0.0)) return diverged_inputs(m, d, n_sub > 1 ? x_prev : x, ref);
                return diverged(m, d, n_sub > 1 ? x_prev : x, xn);
            }
            memcpy(x, xn, sizeof(double) * nx);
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

/* The hold interval [t_k, t_k + T_s) of a model with PWM slots in the exact mode (docs/drives.md §1): the
 * breakpoints of every such slot are merged, and each piece between two of them is integrated with the fixed-step
 * integrator (n_sub RK4 steps per piece) with the leg states of that piece (at its midpoint), Park-transformed at
 * the angle of t_k like the switched inverter's; the other slots keep their held voltages. */
static fj_status pwm_hold(const fj_model *m, fj_data *d, const fj_plant_consts *p, const int n, const int planar2) {
    const int nx = (FJ_NX_PER_JOINT + FJ_NE_PER_JOINT) * n;
    const int n_phys = FJ_NX_PER_JOINT * n;
    const double T_s = m->T_s;
    double bp[FJ_MAX_JOINTS * 16 + 1];
    int nb = 0, exact[FJ_MAX_JOINTS], ne = 0;
    for (int j = 0; j < n; ++j) {
        if (fj_drive_def_of(m->drive[j].kind)->output != FJ_OUT_DUTY || ((const fj_pwm *)&m->drive[j].p)->averaged)
            continue;
        exact[ne++] = j;
        for (int i = 0; i < d->pwm[j].n_bp; ++i) bp[nb++] = d->pwm[j].bp[i];
    }
    sort_small(bp, nb);
    bp[nb++] = T_s;
    double u_d[FJ_MAX_JOINTS], u_q[FJ_MAX_JOINTS];
    memcpy(u_d, d->u_d, sizeof u_d);
    memcpy(u_q, d->u_q, sizeof u_q);
    double *x = d->x;
    double x_prev[FJ_MAX_STATE], k1[FJ_MAX_STATE], k2[FJ_MAX_STATE], k3[FJ_MAX_STATE], k4[FJ_MAX_STATE];
    double xs[FJ_MAX_STATE], xn[FJ_MAX_STATE];
    memcpy(x_prev, x, sizeof(double) * nx);
    double a = 0.0;
    for (int i = 0; i < nb; ++i) {
        const double b = bp[i];
        if (!(b > a)) continue;
        for (int e = 0; e < ne; ++e) {
            const int j = exact[e];
            int8_t s[3];
            pwm_legs_at(m, d, j, 0.5 * (a + b), s);
            const double U0 = m->plant.joint[j].U0;
            fjc_park(d->pwm[j].cos_e, d->pwm[j].sin_e, U0 * s[0], U0 * s[1], U0 * s[2], &u_d[j], &u_q[j]);
        }
        fj_elec_in u;
        fj_elec_in_set(p, n, u_d, u_q, &u);
        const double h = (b - a) / m->n_sub, h2 = 0.5 * h, h6 = h / 6.0;
        for (int sub = 0; sub < m->n_sub; ++sub) {
            double sq[FJ_MAX_JOINTS], cq[FJ_MAX_JOINTS], th[FJ_MAX_JOINTS];
            start_deriv(p, x, sq, cq, th, k1, n, planar2);
            fj_elec_impl(p, n, x, &u, k1);
            fj_axpy_to(xs, x, h2, k1, n_phys);
            stage_deriv(p, x, sq, cq, th, xs, &u, k2, n, planar2);
            fj_axpy_to(xs, x, h2, k2, n_phys);
            stage_deriv(p, x, sq, cq, th, xs, &u, k3, n, planar2);
            fj_axpy_to(xs, x, h, k3, n_phys);
            stage_deriv(p, x, sq, cq, th, xs, &u, k4, n, planar2);
            fj_rk4_final(xn, x, h6, k1, k2, k3, k4, nx);
            memcpy(x, xn, sizeof(double) * nx);
        }
        a = b;
    }
    if (!fj_all_finite(x, nx)) {
        double bad[FJ_MAX_STATE];
        memcpy(bad, x, sizeof(double) * nx);
        return diverged(m, d, x_prev, bad);
    }
    return FJ_OK;
}

static fj_status run_pwm_planar2(const fj_model *m, fj_data *d, int64_t n_samples) {
    return run_loop(m, d, n_samples, 2, 1, 1);
}

static fj_status run_pwm_generic(const fj_model *m, fj_data *d, int64_t n_samples) {
    return run_loop(m, d, n_samples, m->n, 0, 1);
}

fj_status fj_step(const fj_model *m, fj_data *d, int64_t n_samples) {
    if (!m || !d) return FJ_EARG;
    if (m->magic != FJ_MAGIC || d->magic != FJ_MAGIC) return FJ_EINIT;
    if (n_samples < 0) return fj_err_set(&d->err, "n_samples", ">= 0", (double)n_samples);
    if (!model_sane(m, &d->err)) return FJ_EARG;
    /* the planar fast path: the planar two-link arm with undamped joints, unless the n-joint path is asked for */
    const int fast = m->plant.arm.kind == FJ_ARM_PLANAR2 && m->path == FJ_PATH_AUTO && !fj_plant_damped(&m->plant);
    int exact_pwm = 0;
    for (int j = 0; j < m->n; ++j)
        exact_pwm |= fj_drive_def_of(m->drive[j].kind)->output == FJ_OUT_DUTY &&
                     !((const fj_pwm *)&m->drive[j].p)->averaged;
    if (exact_pwm) return fast ? run_pwm_planar2(m, d, n_samples) : run_pwm_generic(m, d, n_samples);
    if (fast) return run_planar2(m, d, n_samples);
    return run_generic(m, d, n_samples);
}

fj_status fj_run(const fj_model *m, fj_data *d, int64_t n_samples) { return fj_step(m, d, n_samples); }
