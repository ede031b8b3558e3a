/* Drive kinds "c_switch", "c_dq", "c_duty": a user controller (csrc/ctrl/fjc_user.h, docs/your-controller.md),
 * compiled at run time into a shared object whose table (fj_user_entry, fj_drive_user.h) the slot's params point
 * to. One kind per output (a kind's output is fixed in the table); the scenario's type "c" picks the kind of the
 * controller's declared output. The controller steps at every `every`-th update of its drive and its output is held
 * in between (the slot's fj_data.out and fj_data.cmd keep it). A non-finite command stops the run as a non-finite
 * drive output (FJ_FAIL_OUT): its sigma_d is set to NaN, which the engine's finite check of the sample sees. */
#include "fj_drive_impl.h"
#include "fj_drive_user.h"
#include "fjc_user.h"

#ifndef FJC_SINGLE_PRECISION
FJ_DRIVE_FITS(fj_drive_user_params, fj_drive_params);
FJ_DRIVE_FITS(fj_drive_user_state, fj_drive_state);
FJ_STATIC_ASSERT(sizeof(((fj_drive_user_state *)0)->user) == FJC_USER_STATE_MAX, user_state_is_FJC_USER_STATE_MAX);
FJ_STATIC_ASSERT(FJ_USER_NENV * sizeof(double) == sizeof(fjc_user_env), env_is_FJ_USER_NENV_doubles);
FJ_STATIC_ASSERT((int)FJC_USER_SWITCH == (int)FJ_OUT_SWITCH && (int)FJC_USER_DQ == (int)FJ_OUT_DQ &&
                     (int)FJC_USER_DUTY == (int)FJ_OUT_DUTY,
                 fjc_user_output_is_fj_drive_output);

static fj_status init_kind(void *params, const fj_drive_env *env, double *band_d, double *band_q, fj_error *err,
                           int output, const char *kind) {
    fj_drive_user_params *p = params;
    const fj_user_entry *e = p->entry;
    const int j = env->j;
    if (!e || e->abi != FJ_USER_ABI) return fj_drive_range(err, j, kind, "entry", "a loaded controller's table", 0.0);
    if (e->output != output) return fj_drive_range(err, j, kind, "entry.output", "the kind's output", e->output);
    if (e->real_bytes != 8 && e->real_bytes != 4)
        return fj_drive_range(err, j, kind, "entry.real_bytes", "8 or 4", e->real_bytes);
    if (e->state_bytes < 0 || e->state_bytes > FJC_USER_STATE_MAX) {
        char r[48];
        snprintf(r, sizeof r, "0 .. FJC_USER_STATE_MAX = %d bytes", FJC_USER_STATE_MAX);
        return fj_drive_range(err, j, kind, "state", r, (double)e->state_bytes);
    }
    if (!p->params && e->n_params > 0) return fj_drive_range(err, j, kind, "params", "set", 0.0);
    if (!p->coeffs && e->coeffs_bytes > 0) return fj_drive_range(err, j, kind, "coeffs", "set", 0.0);
    /* the period: a whole number of update periods */
    const double T_u = env->T_u;
    double every = 1.0;
    if (p->period != 0.0) {
        every = nearbyint(p->period / T_u);
        if (!(isfinite(p->period) && every >= 1.0 && every <= 1e9 && fabs(p->period - every * T_u) <= 1e-9 * p->period)) {
            char r[80];
            snprintf(r, sizeof r, "0 or a whole multiple of the update period T_u = %.6g s", T_u);
            return fj_drive_range(err, j, kind, "period", r, p->period);
        }
    }
    p->every = (int64_t)every;
    p->T_s = every * T_u;
    /* the env the controller's init sees, in the order of fjc_user_env */
    const fj_joint *jp = env->joint;
    const fj_inverter *inv = env->inv;
    const fjc_user_env ue = {p->T_s, T_u, inv->U0, env->u_max, inv->f_pwm, jp->R, jp->L, jp->lambda0, jp->P,
                             env->k_t, jp->k, jp->J, jp->gamma};
    double ev[FJ_USER_NENV];
    memcpy(ev, &ue, sizeof ev);
    if (e->init(p->params, p->coeffs, ev) != 0) {
        char f[96];
        snprintf(f, sizeof f, "ctrl[%d].%s.params (rejected by %.40s_init)", j, kind, e->name ? e->name : "its");
        return fj_err_set(err, f, NULL, 0.0);
    }
    *band_d = *band_q = INFINITY; /* a user controller's surfaces are its own: no quasi-sliding band metrics */
    return FJ_OK;
}
static fj_status init_switch(void *p, void *c, const fj_drive_env *env, double *bd, double *bq, fj_error *err) {
    (void)c;
    return init_kind(p, env, bd, bq, err, FJ_OUT_SWITCH, "c_switch");
}
static fj_status init_dq(void *p, void *c, const fj_drive_env *env, double *bd, double *bq, fj_error *err) {
    (void)c;
    return init_kind(p, env, bd, bq, err, FJ_OUT_DQ, "c_dq");
}
static fj_status init_duty(void *p, void *c, const fj_drive_env *env, double *bd, double *bq, fj_error *err) {
    (void)c;
    return init_kind(p, env, bd, bq, err, FJ_OUT_DUTY, "c_duty");
}

static void reset(const void *params, const void *c, void *state, const fjc_meas *in0, fj_cmd *cmd) {
    (void)c, (void)cmd; /* a duty drive's duties start at 1/2 */
    const fj_drive_user_params *p = params;
    fj_drive_user_state *s = state;
    s->hold = 0;
    s->calls = 0;
    p->entry->reset(p->params, p->coeffs, s->user, (const double *)(const void *)in0);
}

/* one update: the controller's step, or the held output */
static inline FJ_ALWAYS_INLINE void step_kind(const void *params, void *state, const fjc_meas *in, fjc_out *out,
                                              fj_cmd *cmd, const int output) {
    const fj_drive_user_params *p = params;
    fj_drive_user_state *s = state;
    if (s->hold > 0) {
        s->hold -= 1;
        return;
    }
    s->hold = p->every - 1;
    s->calls += 1;
    double o[FJ_USER_NOUT];
    int8_t sc[4];
    p->entry->step(p->params, p->coeffs, s->user, (const double *)(const void *)in, o, sc);
    double bad = 0.0; /* 0 while the command is finite, NaN otherwise */
    if (output == FJ_OUT_SWITCH) {
        out->s[0] = sc[0], out->s[1] = sc[1], out->s[2] = sc[2];
    } else if (output == FJ_OUT_DQ) {
        cmd->u_d = o[0], cmd->u_q = o[1];
        bad = (o[0] - o[0]) + (o[1] - o[1]);
    } else {
        cmd->duty[0] = o[2], cmd->duty[1] = o[3], cmd->duty[2] = o[4];
        bad = (o[2] - o[2]) + (o[3] - o[3]) + (o[4] - o[4]);
    }
    cmd->clipped = sc[3] != 0;
    out->sigma_d = o[5], out->sigma_q = o[6], out->i_q_ref = o[7], out->aux = o[8];
    if (!(bad == 0.0)) out->sigma_d = NAN;
}
static void step_switch(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out,
                        fj_cmd *cmd) {
    (void)c, (void)t;
    step_kind(p, s, in, out, cmd, FJ_OUT_SWITCH);
}
static void step_dq(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out, fj_cmd *cmd) {
    (void)c, (void)t;
    step_kind(p, s, in, out, cmd, FJ_OUT_DQ);
}
static void step_duty(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out,
                      fj_cmd *cmd) {
    (void)c, (void)t;
    step_kind(p, s, in, out, cmd, FJ_OUT_DUTY);
}

/* name, output, tracks tau_d, sliding surfaces, params type, float twin, init, reset, step */
FJ_DRIVE(c_switch) = {"c_switch", FJ_OUT_SWITCH, 1, 0, "fj_drive_user_params", NULL, init_switch, reset, step_switch};
FJ_DRIVE(c_dq) = {"c_dq", FJ_OUT_DQ, 1, 0, "fj_drive_user_params", NULL, init_dq, reset, step_dq};
FJ_DRIVE(c_duty) = {"c_duty", FJ_OUT_DUTY, 1, 0, "fj_drive_user_params", NULL, init_duty, reset, step_duty};
#endif
