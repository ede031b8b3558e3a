/* Drive kind "open_pwm": a constant dq voltage command modulated on the joint's PWM inverter at the measured rotor
 * angle of each update instant, or constant leg duties (docs/drives.md §1). */
#include "fj_drive_impl.h"
#include "fj_drive_open.h"

#ifndef FJC_SINGLE_PRECISION
FJ_DRIVE_FITS(fj_open_pwm_params, fj_drive_params);
FJ_DRIVE_FITS(fj_pwm_mcu, fj_drive_coeffs);

static fj_status init(void *params, void *coeffs, const fj_drive_env *env, double *band_d, double *band_q,
                      fj_error *err) {
    const fj_open_pwm_params *p = params;
    const int j = env->j;
    if (p->modulation < FJC_MOD_SINE || p->modulation > FJC_MOD_DUTY)
        return fj_drive_range(err, j, "open_pwm", "modulation", "0 sine, 1 svpwm, 2 duty", p->modulation);
    if (p->dt_comp != 0 && p->dt_comp != 1) return fj_drive_range(err, j, "open_pwm", "dt_comp", "0 or 1", p->dt_comp);
    const double dv[3] = {p->duty_a, p->duty_b, p->duty_c};
    static const char *const nm[3] = {"duty_a", "duty_b", "duty_c"};
    for (int k = 0; k < 3; ++k)
        if (!(dv[k] >= 0.0 && dv[k] <= 1.0)) return fj_drive_range(err, j, "open_pwm", nm[k], "0 <= duty <= 1", dv[k]);
    if (!isfinite(p->u_d)) return fj_drive_range(err, j, "open_pwm", "u_d", "a finite number [V]", p->u_d);
    if (!isfinite(p->u_q)) return fj_drive_range(err, j, "open_pwm", "u_q", "a finite number [V]", p->u_q);
    fj_pwm_mcu_init(env, p->modulation, p->dt_comp, coeffs);
    *band_d = *band_q = INFINITY;
    return FJ_OK;
}
/* the duties of the command at the measured angle (or the given duties), compensated; returns 1 if clipped */
static int duties(const fj_open_pwm_params *p, const fj_pwm_mcu *c, const fjc_meas *in, double duty[3]) {
    if (p->modulation == FJC_MOD_DUTY) {
        duty[0] = p->duty_a, duty[1] = p->duty_b, duty[2] = p->duty_c;
        fj_pwm_mcu_compensate(c, in, duty);
        return 0;
    }
    double ua, ub;
    fjc_inv_park(in->cos_e, in->sin_e, p->u_d, p->u_q, &ua, &ub);
    return fj_pwm_mcu_duties(c, in, ua, ub, duty);
}
/* the first duties hold from t = 0 */
static void reset(const void *p, const void *c, void *s, const fjc_meas *in0, fj_cmd *cmd) {
    (void)s;
    duties(p, c, in0, cmd->duty);
}
static void step(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out, fj_cmd *cmd) {
    (void)s, (void)t;
    cmd->clipped = duties(p, c, in, cmd->duty);
    out->sigma_d = out->sigma_q = out->i_q_ref = out->aux = 0.0;
}
FJ_DRIVE(open_pwm) = {"open_pwm", FJ_OUT_DUTY, 0, 0, "fj_open_pwm_params", NULL, init, reset, step};
#endif
