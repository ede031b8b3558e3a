/* The drive table: every drive kind a joint's slot can hold, one entry each (fj_engine_impl.h describes an entry).
 * The engine calls only these entries; there is no per-kind switch anywhere else. The order of the table is the
 * kind index the Python front looks up by name (fj_drive_find). */
#include "fj_engine_impl.h"
#include "fj_drives_f32.h"
#include <stdio.h>

/* band = 2 b (4/3) U0 T_s: twice the largest change the control can make to sigma in one sample, with
 * b = d sigma_dot / d u of the plant (1/L for a current surface, k gamma k_t/(J L) for s_tau, kappa/L for DSMC's s_d)
 * (docs/metrics.md). umax2 = 2 (4/3) U0 T_s. */
static double umax2(const fj_model *m, int j) { return m->plant.u_max[j] * m->T_s * 2.0; }

static fj_status named(fj_error *err, int j, const char *kind, const fj_param_ref *ps, int np) {
    char prefix[32];
    snprintf(prefix, sizeof prefix, "ctrl[%d].%s", j, kind);
    return fj_bad_param(err, prefix, ps, np);
}

/* ------------------------------------------------------------------ PD + SM current loop */
static fj_status pd_init(fj_model *m, int j, fj_error *err) {
    fjc_pd_params *p = &m->drive[j].p.pd;
    p->T_s = m->T_s;
    if (fjc_pd_init(p, &m->drive_c[j].pd) != FJC_OK) {
        const fj_param_ref ps[] = {{"k_p", p->k_p, 1}, {"k_d", p->k_d, 1}, {"i_max", p->i_max, 0}, {"T_s", p->T_s, 0}};
        return named(err, j, "pd", ps, 4);
    }
    m->band_d[j] = m->band_q[j] = umax2(m, j) / m->plant.joint[j].L;
    return FJ_OK;
}
static void pd_reset(const fj_model *m, fj_data *d, int j, const fjc_meas *in0) {
    (void)m, (void)in0;
    fjc_pd_reset(&d->drive[j].pd);
}
static void pd_step(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in) {
    (void)t;
    fjc_pd_step(&m->drive[j].p.pd, &m->drive_c[j].pd, &d->drive[j].pd, in, &d->out[j]);
}
static const fj_drive_def pd = {"pd", FJ_OUT_SWITCH, 1, pd_init, pd_reset, pd_step};

/* ------------------------------------------------------------------ DSMC */
static fj_status dsmc_init(fj_model *m, int j, fj_error *err) {
    fjc_dsmc_params *p = &m->drive[j].p.dsmc;
    p->T_s = m->T_s;
    if (fjc_dsmc_init(p, &m->drive_c[j].dsmc) != FJC_OK) {
        const fj_param_ref ps[] = {{"c0", p->c0, 0}, {"c1", p->c1, 0}, {"kappa", p->kappa, 0}, {"T_s", p->T_s, 0}};
        return named(err, j, "dsmc", ps, 4);
    }
    const fj_joint *jp = &m->plant.joint[j];
    m->band_d[j] = umax2(m, j) * p->kappa / jp->L;
    m->band_q[j] = umax2(m, j) * jp->k * jp->gamma * m->plant.k_t[j] / (jp->J * jp->L);
    return FJ_OK;
}
static void dsmc_reset(const fj_model *m, fj_data *d, int j, const fjc_meas *in0) {
    (void)m, (void)in0;
    fjc_dsmc_reset(&d->drive[j].dsmc);
}
static void dsmc_step(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in) {
    (void)t;
    fjc_dsmc_step(&m->drive[j].p.dsmc, &m->drive_c[j].dsmc, &d->drive[j].dsmc, in, &d->out[j]);
}
static const fj_drive_def dsmc = {"dsmc", FJ_OUT_SWITCH, 1, dsmc_init, dsmc_reset, dsmc_step};

/* ------------------------------------------------------------------ SME + SM current loop */
static fj_status sme_init(fj_model *m, int j, fj_error *err) {
    fjc_sme_params *q = &m->drive[j].p.sme;
    q->T_s = m->T_s;
    if (fjc_sme_init(q, &m->drive_c[j].sme) != FJC_OK) {
        const fj_param_ref ps[] = {{"c0", q->c0, 0}, {"c1", q->c1, 0}, {"M_s", q->M_s, 0}, {"mu", q->mu, 0},
                                   {"i_max", q->i_max, 0}, {"k_t", q->k_t, 0}, {"a_hat", q->a_hat, 1},
                                   {"b_hat", q->b_hat, 0}, {"T_s", q->T_s, 0}};
        return named(err, j, "sme", ps, 9);
    }
    m->band_d[j] = m->band_q[j] = umax2(m, j) / m->plant.joint[j].L;
    return FJ_OK;
}
static void sme_reset(const fj_model *m, fj_data *d, int j, const fjc_meas *in0) {
    (void)m;
    fjc_sme_reset(&d->drive[j].sme, in0);
}
static void sme_step(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in) {
    (void)t;
    fjc_sme_step(&m->drive[j].p.sme, &m->drive_c[j].sme, &d->drive[j].sme, in, &d->out[j]);
}
static const fj_drive_def sme = {"sme", FJ_OUT_SWITCH, 1, sme_init, sme_reset, sme_step};

/* ------------------------------------------------------------------ open loop: tables */
static fj_status open_init(fj_model *m, int j, fj_error *err) {
    const fj_open_params *p = &m->drive[j].p.open;
    char f[64];
    if (!p->table || p->n_table < 1) {
        snprintf(f, sizeof f, "ctrl[%d].table", j);
        return fj_err_set(err, f, "at least 1 row", (double)p->n_table);
    }
    for (int64_t r = 0; r < 4 * p->n_table; ++r)
        if (!isfinite(p->table[r])) {
            snprintf(f, sizeof f, "ctrl[%d].table", j);
            return fj_err_set(err, f, "finite values", p->table[r]);
        }
    for (int64_t r = 1; r < p->n_table; ++r)
        if (!(p->table[4 * r] >= p->table[4 * (r - 1)])) {
            snprintf(f, sizeof f, "ctrl[%d].table times", j);
            return fj_err_set(err, f, "ascending", p->table[4 * r]);
        }
    m->band_d[j] = m->band_q[j] = INFINITY;
    return FJ_OK;
}
static void open_reset(const fj_model *m, fj_data *d, int j, const fjc_meas *in0) {
    (void)m, (void)in0;
    d->drive[j].cursor = 0;
}
/* the row holding at t (last row with t_i <= t; the first row before it) */
static const double *table_row(const fj_open_params *p, int64_t *cursor, double t) {
    int64_t i = *cursor;
    while (i + 1 < p->n_table && p->table[4 * (i + 1)] <= t) ++i;
    *cursor = i;
    return p->table + 4 * i;
}
static void quiet(fjc_out *o) { o->sigma_d = o->sigma_q = o->i_q_ref = o->aux = 0.0; }

/* open_switch: s_k = +1 where the row's value is > 0, else -1 */
static void open_switch_step(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in) {
    (void)in;
    const double *row = table_row(&m->drive[j].p.open, &d->drive[j].cursor, t);
    fjc_out *out = &d->out[j];
    for (int k = 0; k < 3; ++k) out->s[k] = (int8_t)(row[1 + k] > 0.0 ? 1 : -1);
    quiet(out);
}
static const fj_drive_def open_switch = {"open_switch", FJ_OUT_SWITCH, 0, open_init, open_reset, open_switch_step};

/* open_dq: (u_d, u_q) linearly interpolated between rows, held outside the table */
static void open_dq_step(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in) {
    (void)in;
    const fj_open_params *p = &m->drive[j].p.open;
    const double *row = table_row(p, &d->drive[j].cursor, t);
    double ud = row[1], uq = row[2];
    if (d->drive[j].cursor + 1 < p->n_table && t >= row[0] && row[4] > row[0]) {
        const double *nx = row + 4;
        const double f = (t - row[0]) / (nx[0] - row[0]);
        ud += f * (nx[1] - row[1]);
        uq += f * (nx[2] - row[2]);
    }
    d->u_d[j] = ud;
    d->u_q[j] = uq;
    fjc_out *out = &d->out[j];
    out->s[0] = out->s[1] = out->s[2] = 0;
    quiet(out);
}
static const fj_drive_def open_dq = {"open_dq", FJ_OUT_DQ, 0, open_init, open_reset, open_dq_step};

/* ------------------------------------------------------------------ zero voltage */
/* short: u_d = u_q = 0, all three phases on the same rail (short-circuit braking); no parameters */
static fj_status short_init(fj_model *m, int j, fj_error *err) {
    (void)err;
    m->band_d[j] = m->band_q[j] = INFINITY;
    return FJ_OK;
}
static void short_step(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in) {
    (void)m, (void)t, (void)in;
    d->u_d[j] = d->u_q[j] = 0.0;
    fjc_out *out = &d->out[j];
    out->s[0] = out->s[1] = out->s[2] = 0;
    quiet(out);
}
static const fj_drive_def short_ = {"short", FJ_OUT_DQ, 0, short_init, NULL, short_step};

/* ------------------------------------------------------------------ single precision: pd_f32, dsmc_f32, sme_f32
 * The same controller sources compiled with FJC_SINGLE_PRECISION (the code an MCU with a single-precision FPU runs,
 * docs/embedded.md), behind the bridge of fj_drives_f32.h. Their parameters are the double kind's union member
 * (pd, dsmc, sme), rounded to float at init; the measurement is rounded to float every sample; the outputs are
 * widened back. The bands are those of the double kind. */
static void meas_f32(const fjc_meas *in, float f[FJF_NIN]) {
    f[FJF_TAU] = (float)in->tau;
    f[FJF_TAU_DOT] = (float)in->tau_dot;
    f[FJF_TAU_DDOT] = (float)in->tau_ddot;
    f[FJF_I_D] = (float)in->i_d;
    f[FJF_I_Q] = (float)in->i_q;
    f[FJF_THETA_E] = (float)in->theta_e;
    f[FJF_COS_E] = (float)in->cos_e;
    f[FJF_SIN_E] = (float)in->sin_e;
    f[FJF_TAU_D] = (float)in->ref.tau_d;
    f[FJF_TAU_D_DOT] = (float)in->ref.tau_d_dot;
    f[FJF_TAU_D_DDOT] = (float)in->ref.tau_d_ddot;
    f[FJF_TAU_D_DDDOT] = (float)in->ref.tau_d_dddot;
}
static void out_f64(const float o[FJF_NOUT], fjc_out *out) {
    out->sigma_d = o[FJF_SIGMA_D];
    out->sigma_q = o[FJF_SIGMA_Q];
    out->i_q_ref = o[FJF_I_Q_REF];
    out->aux = o[FJF_AUX];
}
/* the double params that do not survive the rounding to float (overflow to inf, or a non-zero value flushed to 0):
 * the first one is named; FJ_OK if none */
static fj_status f32_check(fj_error *err, int j, const char *kind, const char *const *names, const double *v, int n) {
    for (int i = 0; i < n; ++i) {
        const float f = (float)v[i];
        if ((isinf(f) && isfinite(v[i])) || (f == 0.0f && v[i] != 0.0)) {
            char fld[48];
            snprintf(fld, sizeof fld, "ctrl[%d].%s.%s", j, kind, names[i]);
            return fj_err_set(err, fld, "representable in float", v[i]);
        }
    }
    return FJ_OK;
}
/* the float init rejected what the double one accepted (a derived coefficient out of float range) */
static fj_status f32_range(fj_error *err, int j, const char *kind, double T_s) {
    char f[32];
    snprintf(f, sizeof f, "ctrl[%d].%s", j, kind);
    return fj_err_set(err, f, "float coefficients in range", T_s);
}

static fj_status pd_f32_init(fj_model *m, int j, fj_error *err) {
    const fj_status st = pd_init(m, j, err);
    if (st != FJ_OK) return st;
    const fjc_pd_params *p = &m->drive[j].p.pd;
    const double v[4] = {p->k_p, p->k_d, p->i_max, p->T_s};
    static const char *const names[4] = {"k_p", "k_d", "i_max", "T_s"};
    if (f32_check(err, j, "pd_f32", names, v, 4) != FJ_OK) return FJ_EARG;
    if (fjf_pd_init(v, m->drive_c[j].f32)) return f32_range(err, j, "pd_f32", p->T_s);
    return FJ_OK;
}
static void pd_f32_reset(const fj_model *m, fj_data *d, int j, const fjc_meas *in0) {
    (void)m, (void)in0;
    fjf_pd_reset(d->drive[j].f32);
}
static void pd_f32_step(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in) {
    (void)t;
    float f[FJF_NIN], o[FJF_NOUT];
    meas_f32(in, f);
    fjf_pd_step(m->drive_c[j].f32, d->drive[j].f32, f, d->out[j].s, o);
    out_f64(o, &d->out[j]);
}
static const fj_drive_def pd_f32 = {"pd_f32", FJ_OUT_SWITCH, 1, pd_f32_init, pd_f32_reset, pd_f32_step};

static fj_status dsmc_f32_init(fj_model *m, int j, fj_error *err) {
    const fj_status st = dsmc_init(m, j, err);
    if (st != FJ_OK) return st;
    const fjc_dsmc_params *p = &m->drive[j].p.dsmc;
    const double v[4] = {p->c0, p->c1, p->kappa, p->T_s};
    static const char *const names[4] = {"c0", "c1", "kappa", "T_s"};
    if (f32_check(err, j, "dsmc_f32", names, v, 4) != FJ_OK) return FJ_EARG;
    if (fjf_dsmc_init(v, m->drive_c[j].f32)) return f32_range(err, j, "dsmc_f32", p->T_s);
    return FJ_OK;
}
static void dsmc_f32_reset(const fj_model *m, fj_data *d, int j, const fjc_meas *in0) {
    (void)m, (void)in0;
    fjf_dsmc_reset(d->drive[j].f32);
}
static void dsmc_f32_step(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in) {
    (void)t;
    float f[FJF_NIN], o[FJF_NOUT];
    meas_f32(in, f);
    fjf_dsmc_step(m->drive_c[j].f32, d->drive[j].f32, f, d->out[j].s, o);
    out_f64(o, &d->out[j]);
}
static const fj_drive_def dsmc_f32 = {"dsmc_f32", FJ_OUT_SWITCH, 1, dsmc_f32_init, dsmc_f32_reset, dsmc_f32_step};

static fj_status sme_f32_init(fj_model *m, int j, fj_error *err) {
    const fj_status st = sme_init(m, j, err);
    if (st != FJ_OK) return st;
    const fjc_sme_params *q = &m->drive[j].p.sme;
    const double v[9] = {q->c0, q->c1, q->M_s, q->mu, q->i_max, q->k_t, q->a_hat, q->b_hat, q->T_s};
    static const char *const names[9] = {"c0", "c1", "M_s", "mu", "i_max", "k_t", "a_hat", "b_hat", "T_s"};
    if (f32_check(err, j, "sme_f32", names, v, 9) != FJ_OK) return FJ_EARG;
    if (fjf_sme_init(v, m->drive_c[j].f32)) return f32_range(err, j, "sme_f32", q->T_s);
    return FJ_OK;
}
static void sme_f32_reset(const fj_model *m, fj_data *d, int j, const fjc_meas *in0) {
    (void)m;
    float f[FJF_NIN];
    meas_f32(in0, f);
    fjf_sme_reset(d->drive[j].f32, f);
}
static void sme_f32_step(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in) {
    (void)t;
    float f[FJF_NIN], o[FJF_NOUT];
    meas_f32(in, f);
    fjf_sme_step(m->drive_c[j].f32, d->drive[j].f32, f, d->out[j].s, o);
    out_f64(o, &d->out[j]);
}
static const fj_drive_def sme_f32 = {"sme_f32", FJ_OUT_SWITCH, 1, sme_f32_init, sme_f32_reset, sme_f32_step};


/* ------------------------------------------------------------------ PWM drives (FJ_OUT_DUTY, docs/drives.md) */
/* Validate the carrier of slot j and derive its timing: T_c a whole number of samples (even in the exact mode, so
 * that each sample lies in one half period; a multiple of `updates` when averaged), 0 <= t_d < T_c/2. */
static fj_status pwm_init(fj_model *m, int j, const char *kind, const fj_pwm *pw, int allow_duty, fj_error *err) {
    char f[32], r[48];
    snprintf(f, sizeof f, "ctrl[%d].%s.f_pwm", j, kind);
    if (!(pw->f_pwm > 0.0 && isfinite(pw->f_pwm))) return fj_err_set(err, f, "a finite number > 0 [Hz]", pw->f_pwm);
    const double ratio = 1.0 / (pw->f_pwm * m->T_s);
    const int64_t n_c = (int64_t)llround(ratio);
    const int64_t step = pw->averaged ? (pw->updates == 2 ? 2 : 1) : 2;
    if (n_c < step || fabs(ratio - (double)n_c) > 1e-9 * ratio || n_c % step) {
        snprintf(r, sizeof r, "1/(%sk T_s), k = 1, 2, .., T_s = %g s", step == 2 ? "2 " : "", m->T_s);
        return fj_err_set(err, f, r, pw->f_pwm);
    }
    snprintf(f, sizeof f, "ctrl[%d].%s.updates", j, kind);
    if (pw->updates != 1 && pw->updates != 2) return fj_err_set(err, f, "1 or 2", pw->updates);
    snprintf(f, sizeof f, "ctrl[%d].%s.modulation", j, kind);
    if (pw->modulation < 0 || pw->modulation > (allow_duty ? FJC_MOD_DUTY : FJC_MOD_SVPWM))
        return fj_err_set(err, f, allow_duty ? "0 sine, 1 svpwm, 2 duty" : "0 sine, 1 svpwm", pw->modulation);
    snprintf(f, sizeof f, "ctrl[%d].%s.averaged", j, kind);
    if (pw->averaged != 0 && pw->averaged != 1) return fj_err_set(err, f, "0 or 1", pw->averaged);
    snprintf(f, sizeof f, "ctrl[%d].%s.dt_comp", j, kind);
    if (pw->dt_comp != 0 && pw->dt_comp != 1) return fj_err_set(err, f, "0 or 1", pw->dt_comp);
    const double T_c = (double)n_c * m->T_s;
    snprintf(f, sizeof f, "ctrl[%d].%s.dead_time", j, kind);
    snprintf(r, sizeof r, "0 <= t_d < T_c/2 = %g s", 0.5 * T_c);
    if (!(pw->dead_time >= 0.0 && pw->dead_time < 0.5 * T_c)) return fj_err_set(err, f, r, pw->dead_time);
    fj_pwm_coeffs *pc = &m->pwm_c[j];
    pc->n_c = n_c;
    pc->n_u = n_c / pw->updates;
    pc->T_c = T_c;
    pc->T_u = (double)pc->n_u * m->T_s;
    m->band_d[j] = m->band_q[j] = INFINITY;
    return FJ_OK;
}
static const fj_pwm *pwm_of(const fj_model *m, int j) { return (const fj_pwm *)&m->drive[j].p; }
static void pwm_set_all(fj_pwm_data *w, const double duty[3]) {
    for (int k = 0; k < 3; ++k) w->duty_next[k] = w->duty[k] = w->duty_prev[k] = duty[k];
}
/* At the start of each half period: the previous half's duties are kept for the dead-time look-back, and the duties
 * computed at the last update instant take effect (at every half with two updates, at the period's start with one).
 * Returns 1 at an update instant (the drive computes the duties of the next update period). */
static int pwm_begin(const fj_model *m, fj_data *d, int j) {
    const fj_pwm_coeffs *pc = &m->pwm_c[j];
    fj_pwm_data *w = &d->pwm[j];
    const int64_t kc = d->k % pc->n_c;
    const int64_t n_h = pc->n_c / 2;
    const int half_start = pc->n_c == 1 ? 1 : (kc % n_h == 0);
    if (half_start) {
        const int take = pwm_of(m, j)->updates == 2 || kc == 0;
        for (int k = 0; k < 3; ++k) {
            w->duty_prev[k] = w->duty[k];
            if (take) w->duty[k] = w->duty_next[k];
        }
    }
    return kc % pc->n_u == 0;
}
/* dead-time compensation of duties from the measured phase currents */
static void pwm_compensate(const fj_model *m, int j, const fjc_meas *in, double duty[3]) {
    const fj_pwm *pw = pwm_of(m, j);
    if (pw->dt_comp && pw->dead_time > 0.0) {
        double ia, ib, ip[3];
        fjc_inv_park(in->cos_e, in->sin_e, in->i_d, in->i_q, &ia, &ib);
        fjc_inv_clarke(ia, ib, ip);
        fjc_deadtime_comp(ip, pw->dead_time * pw->f_pwm, duty);
    }
}
/* duties of the alpha-beta command u, compensated */
static int pwm_modulate(const fj_model *m, int j, const fjc_meas *in, double ua, double ub, double duty[3]) {
    const int over = fjc_modulate(pwm_of(m, j)->modulation, ua, ub, m->plant.joint[j].U0, duty);
    pwm_compensate(m, j, in, duty);
    return over;
}

/* open_pwm: constant (u_d, u_q) at the measured angle of each update instant, or constant duties */
static fj_status open_pwm_init(fj_model *m, int j, fj_error *err) {
    const fj_open_pwm_params *p = &m->drive[j].p.open_pwm;
    fj_status st = pwm_init(m, j, "open_pwm", &p->pwm, 1, err);
    if (st != FJ_OK) return st;
    char f[32];
    const double dv[3] = {p->duty_a, p->duty_b, p->duty_c};
    static const char *const nm[3] = {"duty_a", "duty_b", "duty_c"};
    for (int k = 0; k < 3; ++k) {
        snprintf(f, sizeof f, "ctrl[%d].open_pwm.%s", j, nm[k]);
        if (!(dv[k] >= 0.0 && dv[k] <= 1.0)) return fj_err_set(err, f, "0 <= duty <= 1", dv[k]);
    }
    snprintf(f, sizeof f, "ctrl[%d].open_pwm.u_d", j);
    if (!isfinite(p->u_d)) return fj_err_set(err, f, "a finite number [V]", p->u_d);
    snprintf(f, sizeof f, "ctrl[%d].open_pwm.u_q", j);
    if (!isfinite(p->u_q)) return fj_err_set(err, f, "a finite number [V]", p->u_q);
    return FJ_OK;
}
static void open_pwm_duty(const fj_model *m, fj_data *d, int j, const fjc_meas *in, double duty[3]) {
    const fj_open_pwm_params *p = &m->drive[j].p.open_pwm;
    if (p->pwm.modulation == FJC_MOD_DUTY) {
        duty[0] = p->duty_a, duty[1] = p->duty_b, duty[2] = p->duty_c;
        pwm_compensate(m, j, in, duty);
        return;
    }
    double ua, ub;
    fjc_inv_park(in->cos_e, in->sin_e, p->u_d, p->u_q, &ua, &ub);
    d->pwm[j].n_clipped += pwm_modulate(m, j, in, ua, ub, duty);
}
static void open_pwm_reset(const fj_model *m, fj_data *d, int j, const fjc_meas *in0) {
    double duty[3];
    open_pwm_duty(m, d, j, in0, duty);
    pwm_set_all(&d->pwm[j], duty);
    d->pwm[j].n_clipped = 0;
}
static void open_pwm_step(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in) {
    (void)t;
    if (pwm_begin(m, d, j)) open_pwm_duty(m, d, j, in, d->pwm[j].duty_next);
    quiet(&d->out[j]);
}
static const fj_drive_def open_pwm = {"open_pwm", FJ_OUT_DUTY, 0, open_pwm_init, open_pwm_reset, open_pwm_step};

/* foc: outer torque loop (i_q*), PI current loops, modulation (docs/drives.md §4) */
static fj_status foc_init(fj_model *m, int j, fj_error *err) {
    fj_foc_drive_params *p = &m->drive[j].p.foc;
    fj_status st = pwm_init(m, j, "foc", &p->pwm, 0, err);
    if (st != FJ_OK) return st;
    const double T_u = m->pwm_c[j].T_u;
    char f[32], r[48];
    snprintf(f, sizeof f, "ctrl[%d].foc.outer", j);
    if (p->outer < FJ_FOC_OUTER_PD || p->outer > FJ_FOC_OUTER_FF) return fj_err_set(err, f, "0 pd, 1 sme, 2 ff", p->outer);
    if (p->outer == FJ_FOC_OUTER_PD) {
        p->pd.T_s = T_u;
        if (fjc_pd_init(&p->pd, &m->drive_c[j].foc.pd) != FJC_OK) {
            const fj_param_ref ps[] = {{"k_p", p->pd.k_p, 1}, {"k_d", p->pd.k_d, 1}, {"i_max", p->pd.i_max, 0}};
            snprintf(f, sizeof f, "ctrl[%d].foc.pd", j);
            return fj_bad_param(err, f, ps, 3);
        }
    } else if (p->outer == FJ_FOC_OUTER_SME) {
        fjc_sme_params *q = &p->sme;
        q->T_s = T_u;
        if (fjc_sme_init(q, &m->drive_c[j].foc.sme) != FJC_OK) {
            const fj_param_ref ps[] = {{"c0", q->c0, 0}, {"c1", q->c1, 0}, {"M_s", q->M_s, 0}, {"mu", q->mu, 0},
                                       {"i_max", q->i_max, 0}, {"k_t", q->k_t, 0}, {"a_hat", q->a_hat, 1},
                                       {"b_hat", q->b_hat, 0}};
            snprintf(f, sizeof f, "ctrl[%d].foc.sme", j);
            return fj_bad_param(err, f, ps, 8);
        }
    }
    fjc_foc_params *c = &p->foc;
    c->T_s = T_u;
    if (!(c->u_lim > 0.0)) c->u_lim = fjc_mod_linear_limit(p->pwm.modulation, m->plant.joint[j].U0);
    const double wmax = fjc_foc_max_bandwidth(T_u);
    snprintf(f, sizeof f, "ctrl[%d].foc.bandwidth", j);
    snprintf(r, sizeof r, "0 < omega_c <= 0.4591/T_u = %.6g rad/s", wmax);
    if (!(c->bandwidth > 0.0 && c->bandwidth <= wmax)) return fj_err_set(err, f, r, c->bandwidth);
    if (fjc_foc_init(c, &m->drive_c[j].foc.foc) != FJC_OK) {
        const fj_param_ref ps[] = {{"R", c->R, 1}, {"L", c->L, 0}, {"lambda0", c->lambda0, 1}, {"u_lim", c->u_lim, 0}};
        snprintf(f, sizeof f, "ctrl[%d].foc", j);
        return fj_bad_param(err, f, ps, 4);
    }
    m->band_d[j] = m->band_q[j] = INFINITY;
    return FJ_OK;
}
static void foc_reset(const fj_model *m, fj_data *d, int j, const fjc_meas *in0) {
    const fj_foc_drive_params *p = &m->drive[j].p.foc;
    fj_foc_drive_state *s = &d->drive[j].foc;
    fjc_pd_reset(&s->pd);
    if (p->outer == FJ_FOC_OUTER_SME) fjc_sme_reset(&s->sme, in0);
    fjc_foc_reset(&s->foc);
    const double half[3] = {0.5, 0.5, 0.5};
    pwm_set_all(&d->pwm[j], half);
    d->pwm[j].n_clipped = 0;
}
static void foc_step(const fj_model *m, fj_data *d, int j, double t, const fjc_meas *in) {
    (void)t;
    if (!pwm_begin(m, d, j)) return; /* between update instants the output holds */
    const fj_foc_drive_params *p = &m->drive[j].p.foc;
    const fj_foc_drive_coeffs *c = &m->drive_c[j].foc;
    fj_foc_drive_state *s = &d->drive[j].foc;
    fjc_out outer;
    double iq_ref;
    if (p->outer == FJ_FOC_OUTER_PD) {
        fjc_pd_step(&p->pd, &c->pd, &s->pd, in, &outer);
        iq_ref = outer.i_q_ref;
    } else if (p->outer == FJ_FOC_OUTER_SME) {
        fjc_sme_step(&p->sme, &c->sme, &s->sme, in, &outer);
        iq_ref = outer.i_q_ref;
    } else {
        const fj_joint *jp = &m->plant.joint[j];
        iq_ref = in->ref.tau_d / (jp->gamma * m->plant.k_t[j]);
    }
    double ud, uq, ua, ub;
    int lim = fjc_foc_step(&p->foc, &c->foc, &s->foc, in->i_d, in->i_q, 0.0, iq_ref, in->theta_e, in->cos_e,
                           in->sin_e, &ud, &uq, &ua, &ub);
    lim |= pwm_modulate(m, j, in, ua, ub, d->pwm[j].duty_next);
    d->pwm[j].n_clipped += lim;
    fjc_out *o = &d->out[j];
    o->sigma_d = in->i_d;
    o->sigma_q = in->i_q - iq_ref;
    o->i_q_ref = iq_ref;
    o->aux = uq;
}
/* closed_loop = 0: it tracks tau_d, but it has no sliding surfaces, so the sliding-band metrics do not apply */
static const fj_drive_def foc = {"foc", FJ_OUT_DUTY, 0, foc_init, foc_reset, foc_step};

/* ------------------------------------------------------------------ the table */
const fj_drive_def *const fj_drive_table[] = {&open_switch, &open_dq, &pd,      &dsmc,     &sme,     &short_,
                                              &pd_f32,      &dsmc_f32, &sme_f32, &open_pwm, &foc};
const int fj_drive_table_size = (int)(sizeof fj_drive_table / sizeof fj_drive_table[0]);
