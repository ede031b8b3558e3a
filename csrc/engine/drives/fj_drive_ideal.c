/* Drive kind "ideal": ideal joint-torque tracking, tau = tau_d exactly (docs/task.md §5). Not a drive one can build:
 * the reference against which the task layer is checked in the rigid limit. The engine makes its joint an ideal
 * torque source (fj_plant_set_ideal: the motor and electrics take no part, theta = q + tau_d / k at every sample);
 * the drive itself commands zero volts through the averaged inverter. No parameters, no state. */
#include "fj_drive_impl.h"

#ifndef FJC_SINGLE_PRECISION
static fj_status init(void *params, void *coeffs, const fj_drive_env *env, double *band_d, double *band_q,
                      fj_error *err) {
    (void)params, (void)coeffs, (void)env, (void)err;
    *band_d = *band_q = INFINITY;
    return FJ_OK;
}
static void step(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out, fj_cmd *cmd) {
    (void)p, (void)c, (void)s, (void)t, (void)in;
    cmd->u_d = cmd->u_q = 0.0;
    out->s[0] = out->s[1] = out->s[2] = 0;
    out->sigma_d = out->sigma_q = out->i_q_ref = out->aux = 0.0;
}
FJ_DRIVE(ideal) = {"ideal", FJ_OUT_DQ, 1, 0, NULL, NULL, init, NULL, step};
#endif
