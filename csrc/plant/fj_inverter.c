/* One joint's inverter: validation, the carrier's timing, the state before the first sample and the terminal
 * voltages of a record row (docs/drives.md §1-3). The per-sample functions are in fj_inverter_impl.h. */
#include "fj_inverter_impl.h"
#include <stdio.h>
#include <string.h>

static fj_status bad(fj_error *err, int j, const char *name, const char *range, double v) {
    char f[48];
    snprintf(f, sizeof f, "inverter[%d].%s", j, name);
    return fj_err_set(err, f, range, v);
}

/* the model a drive's output needs when the inverter's kind is FJ_INV_AUTO, and whether a set kind fits it */
static int kind_for(int output) {
    return output == FJ_OUT_SWITCH ? FJ_INV_SWITCHED : output == FJ_OUT_DQ ? FJ_INV_AVERAGED : FJ_INV_PWM;
}
static int fits(int kind, int output) {
    if (output == FJ_OUT_DUTY) return kind == FJ_INV_PWM || kind == FJ_INV_PWM_AVERAGED;
    return kind == kind_for(output);
}

fj_status fj_inverter_init(const fj_inverter *p, int j, int output, double T_s, fj_inverter_coeffs *c,
                           fj_error *err) {
    static const char *const needs[3] = {"1 (switched) or 0 (auto): the drive sets switch states",
                                         "2 (averaged) or 0 (auto): the drive sets dq voltages",
                                         "3 (pwm), 4 (pwm_averaged) or 0 (auto): the drive sets leg duties"};
    memset(c, 0, sizeof *c);
    if (output < FJ_OUT_SWITCH || output > FJ_OUT_DUTY) return bad(err, j, "drive output", "0, 1 or 2", output);
    if (p->kind < FJ_INV_AUTO || p->kind > FJ_INV_PWM_AVERAGED)
        return bad(err, j, "kind", "0 auto, 1 switched, 2 averaged, 3 pwm, 4 pwm_averaged", p->kind);
    const int kind = p->kind == FJ_INV_AUTO ? kind_for(output) : p->kind;
    if (!fits(kind, output)) return bad(err, j, "kind", needs[output], p->kind);
    if (!(p->U0 > 0.0 && isfinite(p->U0))) return bad(err, j, "U0", "a finite number > 0 [V]", p->U0);
    const fj_inverter_loss *l = &p->loss;
    const fj_param_ref ls[] = {{"V0", l->V0, 1}, {"r_on", l->r_on, 1}, {"E_sw", l->E_sw, 1}};
    char f[24];
    snprintf(f, sizeof f, "inverter[%d]", j);
    for (int i = 0; i < 3; ++i)
        if (!(isfinite(ls[i].v) && ls[i].v >= 0.0)) return fj_bad_param(err, f, ls, 3);
    if (l->E_sw > 0.0) {
        const fj_param_ref rs[] = {{"U_ref", l->U_ref, 0}, {"I_ref", l->I_ref, 0}};
        for (int i = 0; i < 2; ++i)
            if (!(isfinite(rs[i].v) && rs[i].v > 0.0)) return fj_bad_param(err, f, rs, 2);
    }
    if (!(isfinite(p->i_peak) && p->i_peak >= 0.0))
        return bad(err, j, "i_peak", "a finite number >= 0 [A] (0: no rating)", p->i_peak);
    if (p->protection < FJ_PROTECT_TRIP || p->protection > FJ_PROTECT_OFF)
        return bad(err, j, "protection", "0 trip, 1 clamp, 2 off", p->protection);
    c->kind = kind;
    c->guard = p->i_peak > 0.0;
    c->loss_on = l->V0 != 0.0 || l->r_on != 0.0 || l->E_sw != 0.0;
    c->U_dc = 2.0 * p->U0;
    c->T_u = T_s;
    if (kind != FJ_INV_PWM && kind != FJ_INV_PWM_AVERAGED) {
        if (p->dead_time != 0.0)
            return bad(err, j, "dead_time", "0: the switched and averaged models have no dead time (a PWM model has)",
                       p->dead_time);
        return FJ_OK;
    }
    /* the carrier: T_c a whole number of samples (even in the exact mode, so that each sample lies in one half
     * period; a multiple of `updates` when averaged), 0 <= t_d < T_c/2 */
    if (!(p->f_pwm > 0.0 && isfinite(p->f_pwm))) return bad(err, j, "f_pwm", "a finite number > 0 [Hz]", p->f_pwm);
    if (p->updates != 1 && p->updates != 2) return bad(err, j, "updates", "1 or 2", p->updates);
    const int averaged = kind == FJ_INV_PWM_AVERAGED;
    const double ratio = 1.0 / (p->f_pwm * T_s);
    const int64_t n_c = (int64_t)llround(ratio);
    const int64_t step = averaged ? (p->updates == 2 ? 2 : 1) : 2;
    if (n_c < step || fabs(ratio - (double)n_c) > 1e-9 * ratio || n_c % step) {
        char r[64];
        snprintf(r, sizeof r, "1/(%sk T_s), k = 1, 2, .., T_s = %g s", step == 2 ? "2 " : "", T_s);
        return bad(err, j, "f_pwm", r, p->f_pwm);
    }
    const double T_c = (double)n_c * T_s;
    if (!(p->dead_time >= 0.0 && p->dead_time < 0.5 * T_c)) {
        char r[48];
        snprintf(r, sizeof r, "0 <= t_d < T_c/2 = %g s", 0.5 * T_c);
        return bad(err, j, "dead_time", r, p->dead_time);
    }
    c->n_c = n_c;
    c->n_u = n_c / p->updates;
    c->updates = p->updates;
    c->T_c = T_c;
    c->T_u = (double)c->n_u * T_s;
    c->half = 0.5 * T_c;
    c->dt_fpwm = p->dead_time * p->f_pwm;
    return FJ_OK;
}

void fj_inverter_set_duties(fj_inverter_state *s, const double duty[3]) {
    for (int i = 0; i < 3; ++i) s->duty_next[i] = s->duty[i] = s->duty_prev[i] = duty[i];
}

void fj_inverter_reset(const fj_inverter_coeffs *c, fj_inverter_state *s) {
    memset(s, 0, sizeof *s);
    const int8_t s0 = c->kind == FJ_INV_AVERAGED ? 0 : 1; /* the averaged model has no switch states */
    s->s[0] = s->s[1] = s->s[2] = s0;
    const double half[3] = {0.5, 0.5, 0.5};
    fj_inverter_set_duties(s, half);
    s->trip_k = -1;
}

void fj_inverter_terminal(const fj_inverter *p, const fj_inverter_coeffs *c, const fj_inverter_state *s,
                          double cos_e, double sin_e, double u_d, double u_q, double v[3]) {
    if (c->kind == FJ_INV_SWITCHED) {
        for (int k = 0; k < 3; ++k) v[k] = p->U0 * s->s[k];
    } else if (c->kind == FJ_INV_AVERAGED) {
        double va, vb;
        fjc_inv_park(cos_e, sin_e, u_d, u_q, &va, &vb);
        fjc_inv_clarke(va, vb, v);
    } else {
        for (int k = 0; k < 3; ++k) v[k] = s->v[k];
    }
}
