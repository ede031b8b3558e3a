/* Drive kind "foc": an outer torque loop (the PD or SME law, or feed-forward) gives i_q*, synchronous-frame PI
 * current loops the dq voltage command, a carrier-based modulator the leg duties of the joint's PWM inverter, at
 * the carrier's update instants (docs/drives.md §4; the laws are csrc/ctrl/fjc_{pd,sme,foc,pwm}.c). */
#include "fj_drive_impl.h"
#include "fj_drive_foc.h"

#ifndef FJC_SINGLE_PRECISION
typedef struct {
    fjc_pd_coeffs pd;
    fjc_sme_coeffs sme;
    fjc_foc_coeffs foc;
    fj_pwm_mcu mcu;       /* modulation and dead-time compensation on this bus */
    double gkt;           /* gamma k_t [N m/A]: the feed-forward outer loop */
} foc_coeffs;
typedef struct {
    fjc_pd_state pd;
    fjc_sme_state sme;
    fjc_foc_state foc;
} foc_state;
FJ_DRIVE_FITS(fj_foc_drive_params, fj_drive_params);
FJ_DRIVE_FITS(foc_coeffs, fj_drive_coeffs);
FJ_DRIVE_FITS(foc_state, fj_drive_state);

static fj_status init(void *params, void *coeffs, const fj_drive_env *env, double *band_d, double *band_q,
                      fj_error *err) {
    fj_foc_drive_params *p = params;
    foc_coeffs *c = coeffs;
    const int j = env->j;
    const double T_u = env->T_u;
    char f[32], r[48];
    if (p->outer < FJ_FOC_OUTER_PD || p->outer > FJ_FOC_OUTER_FF)
        return fj_drive_range(err, j, "foc", "outer", "0 pd, 1 sme, 2 ff", p->outer);
    if (p->modulation != FJC_MOD_SINE && p->modulation != FJC_MOD_SVPWM)
        return fj_drive_range(err, j, "foc", "modulation", "0 sine, 1 svpwm", p->modulation);
    if (p->dt_comp != 0 && p->dt_comp != 1) return fj_drive_range(err, j, "foc", "dt_comp", "0 or 1", p->dt_comp);
    if (p->torque_ff != 0 && p->torque_ff != (p->outer == FJ_FOC_OUTER_PD))
        return fj_drive_range(err, j, "foc", "torque_ff", "0, or 1 with outer = 0 (pd)", p->torque_ff);
    if (p->outer == FJ_FOC_OUTER_PD) {
        p->pd.T_s = T_u;
        if (fjc_pd_init(&p->pd, &c->pd) != FJC_OK) {
            const fj_param_ref ps[] = {{"k_p", p->pd.k_p, 1}, {"k_d", p->pd.k_d, 1}, {"i_max", p->pd.i_max, 0}};
            return fj_drive_bad(err, j, "foc.pd", ps, 3);
        }
    } else if (p->outer == FJ_FOC_OUTER_SME) {
        fjc_sme_params *q = &p->sme;
        q->T_s = T_u;
        if (fjc_sme_init(q, &c->sme) != FJC_OK) {
            const fj_param_ref ps[] = {{"c0", q->c0, 0}, {"c1", q->c1, 0}, {"M_s", q->M_s, 0}, {"mu", q->mu, 0},
                                       {"i_max", q->i_max, 0}, {"k_t", q->k_t, 0}, {"a_hat", q->a_hat, 1},
                                       {"b_hat", q->b_hat, 0}};
            return fj_drive_bad(err, j, "foc.sme", ps, 8);
        }
    }
    fjc_foc_params *fp = &p->foc;
    fp->T_s = T_u;
    if (!(fp->u_lim > 0.0)) fp->u_lim = fjc_mod_linear_limit(p->modulation, env->inv->U0);
    const double wmax = fjc_foc_max_bandwidth(T_u);
    snprintf(f, sizeof f, "ctrl[%d].foc.bandwidth", j);
    snprintf(r, sizeof r, "0 < omega_c <= 0.4591/T_u = %.6g rad/s", wmax);
    if (!(fp->bandwidth > 0.0 && fp->bandwidth <= wmax)) return fj_err_set(err, f, r, fp->bandwidth);
    if (fjc_foc_init(fp, &c->foc) != FJC_OK) {
        const fj_param_ref ps[] = {{"R", fp->R, 1}, {"L", fp->L, 0}, {"lambda0", fp->lambda0, 1},
                                   {"u_lim", fp->u_lim, 0}};
        return fj_drive_bad(err, j, "foc", ps, 4);
    }
    fj_pwm_mcu_init(env, p->modulation, p->dt_comp, &c->mcu);
    c->gkt = env->joint->gamma * env->k_t;
    *band_d = *band_q = INFINITY;
    return FJ_OK;
}
static void reset(const void *params, const void *c, void *state, const fjc_meas *in0, fj_cmd *cmd) {
    (void)c, (void)cmd; /* the duties start at 1/2 */
    const fj_foc_drive_params *p = params;
    foc_state *s = state;
    fjc_pd_reset(&s->pd);
    if (p->outer == FJ_FOC_OUTER_SME) fjc_sme_reset(&s->sme, in0);
    fjc_foc_reset(&s->foc);
    /* the current loops' integrators at the voltage that holds the measured currents at rest, R i (0 when the run
     * starts without current): a drive started in equilibrium stays there, as one that has been running would */
    s->foc.I_d = p->foc.R * in0->i_d;
    s->foc.I_q = p->foc.R * in0->i_q;
}
static void step(const void *params, const void *coeffs, void *state, double t, const fjc_meas *in, fjc_out *o,
                 fj_cmd *cmd) {
    (void)t;
    const fj_foc_drive_params *p = params;
    const foc_coeffs *c = coeffs;
    foc_state *s = state;
    /* outer loop: i_q* */
    fjc_out outer;
    double iq_ref;
    if (p->outer == FJ_FOC_OUTER_PD) {
        fjc_pd_step(&p->pd, &c->pd, &s->pd, in, &outer);
        iq_ref = outer.i_q_ref;
        if (p->torque_ff) {
            /* i_q* = tau_d / (gamma k_t) + the PD law's, within +-i_max */
            iq_ref += in->ref.tau_d / c->gkt;
            iq_ref = iq_ref > p->pd.i_max ? p->pd.i_max : iq_ref < -p->pd.i_max ? -p->pd.i_max : iq_ref;
        }
    } else if (p->outer == FJ_FOC_OUTER_SME) {
        fjc_sme_step(&p->sme, &c->sme, &s->sme, in, &outer);
        iq_ref = outer.i_q_ref;
    } else {
        iq_ref = in->ref.tau_d / c->gkt;
    }
    /* current loops, then the duties of the next update period */
    double ud, uq, ua, ub;
    int lim = fjc_foc_step(&p->foc, &c->foc, &s->foc, in->i_d, in->i_q, 0.0, iq_ref, in->theta_e, in->cos_e,
                           in->sin_e, &ud, &uq, &ua, &ub);
    lim |= fj_pwm_mcu_duties(&c->mcu, in, ua, ub, cmd->duty);
    cmd->clipped = lim;
    o->sigma_d = in->i_d;
    o->sigma_q = in->i_q - iq_ref;
    o->i_q_ref = iq_ref;
    o->aux = uq;
}
/* it tracks tau_d, but it has no sliding surfaces: the sliding-band metrics do not apply */
FJ_DRIVE(foc) = {"foc", FJ_OUT_DUTY, 1, 0, "fj_foc_drive_params", NULL, init, reset, step};
#endif
