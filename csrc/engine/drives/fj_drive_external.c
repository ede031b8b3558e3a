/* Drive kinds "external_switch", "external_dq", "external_duty": the command is set by the caller between fj_step
 * calls in the slot's state (fj_drive_external_state, fj_drive_external.h); the drive applies it at every update.
 * One kind per output, as for the user controllers (fj_drive_user.c). */
#include "fj_drive_impl.h"
#include "fj_drive_external.h"

#ifndef FJC_SINGLE_PRECISION
FJ_DRIVE_FITS(fj_drive_external_state, fj_drive_state);

static fj_status init(void *params, void *coeffs, const fj_drive_env *env, double *band_d, double *band_q,
                      fj_error *err) {
    (void)params, (void)coeffs, (void)env, (void)err;
    *band_d = *band_q = INFINITY; /* no sliding surfaces of the engine's knowing */
    return FJ_OK;
}
static void reset(const void *p, const void *c, void *state, const fjc_meas *in0, fj_cmd *cmd) {
    (void)p, (void)c, (void)in0;
    fj_drive_external_state *s = state;
    memset(s, 0, sizeof *s);
    s->s[0] = s->s[1] = s->s[2] = 1;
    s->duty[0] = s->duty[1] = s->duty[2] = 0.5;
    cmd->duty[0] = cmd->duty[1] = cmd->duty[2] = 0.5;
}
static inline FJ_ALWAYS_INLINE void apply(const void *state, fjc_out *out, fj_cmd *cmd, const int output) {
    const fj_drive_external_state *s = state;
    if (output == FJ_OUT_SWITCH) {
        out->s[0] = s->s[0], out->s[1] = s->s[1], out->s[2] = s->s[2];
    } else if (output == FJ_OUT_DQ) {
        cmd->u_d = s->u_d, cmd->u_q = s->u_q;
    } else {
        cmd->duty[0] = s->duty[0], cmd->duty[1] = s->duty[1], cmd->duty[2] = s->duty[2];
    }
    cmd->clipped = s->clipped != 0;
    out->sigma_d = s->sigma_d, out->sigma_q = s->sigma_q, out->i_q_ref = s->i_q_ref, out->aux = s->aux;
}
static void step_switch(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out,
                        fj_cmd *cmd) {
    (void)p, (void)c, (void)t, (void)in;
    apply(s, out, cmd, FJ_OUT_SWITCH);
}
static void step_dq(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out, fj_cmd *cmd) {
    (void)p, (void)c, (void)t, (void)in;
    apply(s, out, cmd, FJ_OUT_DQ);
}
static void step_duty(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out,
                      fj_cmd *cmd) {
    (void)p, (void)c, (void)t, (void)in;
    apply(s, out, cmd, FJ_OUT_DUTY);
}

/* name, output, tracks tau_d, sliding surfaces, params type, float twin, init, reset, step */
FJ_DRIVE(external_switch) = {"external_switch", FJ_OUT_SWITCH, 1, 0, NULL, NULL, init, reset, step_switch};
FJ_DRIVE(external_dq) = {"external_dq", FJ_OUT_DQ, 1, 0, NULL, NULL, init, reset, step_dq};
FJ_DRIVE(external_duty) = {"external_duty", FJ_OUT_DUTY, 1, 0, NULL, NULL, init, reset, step_duty};
#endif
