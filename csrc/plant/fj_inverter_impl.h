/* One joint's inverter over one sample, inline for the engine's hot path (docs/model.md §5, docs/drives.md §1-3).
 * Every function takes the inverter's own params, coeffs and state: the plant never sees the engine's model.
 *
 * Switched: u_k = s_k U0 held over [t_k, t_k + T_s), Park-transformed with the true angle of t_k.
 * Averaged: the dq command held, clipped radially onto the hexagon of the six active vectors.
 * PWM carrier: centre-aligned (triangular) of period T_c, in each half period a V-shaped ramp: leg k is high (+U0) in
 * the first half from (T_c/2)(1 - d_a) to its end and in the second half from its start to (T_c/2) d_b, so its pulse
 * of width (T_c/2)(d_a + d_b) is centred on the middle of the period (d_a = d_b = d_k with one update per period).
 * The gate g(t) of each half thus has one edge: rising at e = (T_c/2)(1 - d) in the first half, falling at
 * e = (T_c/2) d in the second.
 * Dead time t_d: both devices of the leg are off for t_d after each gate edge, and the phase current i_k flows
 * through a diode: to the -U0 rail if i_k > 0, to +U0 if i_k < 0. So the leg output is g(t) AND g(t - t_d) for
 * i_k > 0 (the rising edge delayed), g(t) OR g(t - t_d) for i_k < 0 (the falling edge delayed), g(t) for i_k = 0
 * (the sign of i_k taken at the start of the sample). Internal. */
#ifndef FJ_INVERTER_IMPL_H
#define FJ_INVERTER_IMPL_H
#include "fj_inverter.h"
#include "fj_base_impl.h"
#include "fjc_transform_impl.h"
#include <math.h>

/* ------------------------------------------------------------------ leg model of the PWM carrier */
/* the gate of a half period of parity h (0 first, 1 second) with duty d at half-local time tau in [0, T_c/2) */
static inline int fj_pwm_gate(int h, double d, double half, double tau) {
    return h == 0 ? tau >= half * (1.0 - d) : tau < half * d;
}
/* the edge of that half (half-local time) */
static inline double fj_pwm_edge(int h, double d, double half) { return h == 0 ? half * (1.0 - d) : half * d; }

/* leg output at half-local time tau of the current half (parity h, duty d; previous half duty d_prev, the other
 * parity), dead time td, current sign sg (+1, -1, 0) */
static inline int fj_pwm_leg(int h, double d, double d_prev, double half, double td, int sg, double tau) {
    const int g = fj_pwm_gate(h, d, half, tau);
    if (td <= 0.0 || sg == 0) return g;
    const double tl = tau - td;
    const int gd = tl >= 0.0 ? fj_pwm_gate(h, d, half, tl) : fj_pwm_gate(1 - h, d_prev, half, tl + half);
    return sg > 0 ? (g & gd) : (g | gd);
}

/* The leg states at time tau after t_k = k T_s (inside the sample). */
static inline void fj_pwm_legs_at(const fj_inverter *p, const fj_inverter_coeffs *c, const fj_inverter_state *s,
                                  int64_t k, double T_s, double tau, int8_t legs[3]) {
    const int64_t n_h = c->n_c / 2, kc = k % c->n_c;
    const int h = kc >= n_h;
    const double half = (double)n_h * T_s;
    const double t_loc = (double)(kc - h * n_h) * T_s + tau;
    for (int i = 0; i < 3; ++i)
        legs[i] = fj_pwm_leg(h, s->duty[i], s->duty_prev[i], half, p->dead_time, s->sign_i[i], t_loc) ? 1 : -1;
}

/* ------------------------------------------------------------------ losses, phase currents, the averaged hexagon
 * (the template fj_inverter_tpl_impl.h: fj_inv_cond, fj_inv_sw, fj_phase_currents, fj_inverter_loss_sample,
 * fj_avg_inverter_cs; also instantiated for the batched lanes) */
#include "fj_inst_impl.h"
#include "fj_inverter_tpl_impl.h"

/* Loss energy of one sample: conduction at the currents of t_k held over T_s, plus E_sw per leg transition
 * (n_tr[k] of them, at the current of t_k). Sets s->p_loss and o->e_loss, o->e_sw. */
static inline void fj_inverter_losses(const fj_inverter *p, const fj_inverter_coeffs *c, fj_inverter_state *s,
                                      const double ip[3], const double n_tr[3], double T_s, fj_inverter_out *o) {
    fj_inverter_loss_sample(&p->loss, c->U_dc, ip, n_tr, T_s, &s->p_loss, &o->e_loss, &o->e_sw);
}

/* ------------------------------------------------------------------ the kinds, one sample each
 * Each takes the drive's command of t_k, the true angle (c_e, s_e) and dq currents of t_k, and sets the dq
 * voltages held over the sample (*u_d, *u_q: the mean over the sample for the PWM kinds) and o. */

/* Switched: u_k = s_k U0 (cmd = the switch states), transitions counted from the second sample on. */
static inline FJ_ALWAYS_INLINE void fj_inverter_switched(const fj_inverter *p, const fj_inverter_coeffs *c,
                                                         fj_inverter_state *s, int64_t k, const int8_t cmd[3],
                                                         double c_e, double s_e, double i_d, double i_q, double T_s,
                                                         double *u_d, double *u_q, fj_inverter_out *o) {
    const int8_t p0 = s->s[0], p1 = s->s[1], p2 = s->s[2];
    s->s[0] = cmd[0];
    s->s[1] = cmd[1];
    s->s[2] = cmd[2];
    fjc_park(c_e, s_e, p->U0 * cmd[0], p->U0 * cmd[1], p->U0 * cmd[2], u_d, u_q);
    o->n_tr = k > 0 ? (p0 != cmd[0]) + (p1 != cmd[1]) + (p2 != cmd[2]) : 0;
    if (c->loss_on) {
        double ip[3];
        fj_phase_currents(c_e, s_e, i_d, i_q, ip);
        const double n_tr[3] = {k > 0 && p0 != cmd[0], k > 0 && p1 != cmd[1], k > 0 && p2 != cmd[2]};
        fj_inverter_losses(p, c, s, ip, n_tr, T_s, o);
    }
}

/* Averaged: the dq command (u_d_cmd, u_q_cmd) clipped to the hexagon, conduction losses only (no switching
 * instants). */
static inline FJ_ALWAYS_INLINE void fj_inverter_averaged(const fj_inverter *p, const fj_inverter_coeffs *c,
                                                         fj_inverter_state *s, double u_d_cmd, double u_q_cmd,
                                                         double c_e, double s_e, double i_d, double i_q, double T_s,
                                                         double *u_d, double *u_q, fj_inverter_out *o) {
    *u_d = u_d_cmd;
    *u_q = u_q_cmd;
    o->n_tr = 0;
    o->clipped = fj_avg_inverter_cs(c_e, s_e, p->U0, u_d, u_q);
    if (c->loss_on) {
        double ip[3];
        const double none[3] = {0.0, 0.0, 0.0};
        fj_phase_currents(c_e, s_e, i_d, i_q, ip);
        fj_inverter_losses(p, c, s, ip, none, T_s, o);
    }
}

/* PWM kinds, before the drive at t_k: at the start of each half period the previous half's duties are kept for the
 * dead-time look-back, and the duties taken at the last update instant are loaded (at every half with two updates,
 * at the period's start with one). Returns 1 at an update instant: the drive computes, and its duties are taken. */
static inline int fj_inverter_begin(const fj_inverter_coeffs *c, fj_inverter_state *s, int64_t k) {
    const int64_t kc = k % c->n_c;
    const int64_t n_h = c->n_c / 2;
    const int half_start = c->n_c == 1 ? 1 : (kc % n_h == 0);
    if (half_start) {
        const int take = c->updates == 2 || kc == 0;
        for (int i = 0; i < 3; ++i) {
            s->duty_prev[i] = s->duty[i];
            if (take) s->duty[i] = s->duty_next[i];
        }
    }
    return kc % c->n_u == 0;
}

static inline void fj_sort_small(double *a, int n) {
    for (int i = 1; i < n; ++i) {
        const double v = a[i];
        int k = i - 1;
        while (k >= 0 && a[k] > v) a[k + 1] = a[k], --k;
        a[k + 1] = v;
    }
}

/* PWM kinds at t_k, after the drive (duty: its duties if update, taken for the next update period): current signs,
 * the switching instants inside the sample (exact) or the mean leg voltages (averaged), the sample's mean dq
 * voltages (held in the averaged mode, recorded in both), the leg states at t_k (s->s), transitions and losses. */
static inline void fj_inverter_pwm(const fj_inverter *p, const fj_inverter_coeffs *c, fj_inverter_state *s,
                                   int64_t k, int update, const double duty_cmd[3], double c_e, double s_e,
                                   double i_d, double i_q, double T_s, double *u_d, double *u_q, fj_inverter_out *o) {
    const double U0 = p->U0;
    if (update)
        for (int i = 0; i < 3; ++i) s->duty_next[i] = duty_cmd[i];
    double ip[3];
    fj_phase_currents(c_e, s_e, i_d, i_q, ip);
    for (int i = 0; i < 3; ++i) s->sign_i[i] = (int8_t)((ip[i] > 0.0) - (ip[i] < 0.0));
    s->cos_e = c_e;
    s->sin_e = s_e;
    double v[3], n_tr[3] = {0.0, 0.0, 0.0};
    if (c->kind == FJ_INV_PWM_AVERAGED) {
        /* mean leg voltage (2 d - 1) U0 less the dead-time error sign(i) 2 U0 t_d f_pwm of a leg that switches
         * (0 < d < 1: a leg held on one rail has no edge, so no dead time); 2 transitions per carrier period of such
         * a leg, counted at its start */
        const int start = k % c->n_c == 0;
        for (int i = 0; i < 3; ++i) {
            const double dk = s->duty[i];
            const int sw = dk > 0.0 && dk < 1.0;
            v[i] = (2.0 * dk - 1.0) * U0 - (sw ? s->sign_i[i] * 2.0 * U0 * c->dt_fpwm : 0.0);
            if (start && sw) n_tr[i] = 2.0;
            s->s[i] = (int8_t)(dk >= 0.5 ? 1 : -1);
        }
        s->n_bp = 0;
    } else {
        /* breakpoints: the edge of the gate g in this half and, with dead time, those of g(t - t_d) */
        const int64_t n_h = c->n_c / 2, kc = k % c->n_c;
        const int h = kc >= n_h;
        const double half = (double)n_h * T_s;
        const double t0 = (double)(kc - h * n_h) * T_s;
        const double td = p->dead_time;
        int nb = 0;
        for (int i = 0; i < 3; ++i) {
            double e[4];
            int ne = 0;
            e[ne++] = fj_pwm_edge(h, s->duty[i], half);
            if (td > 0.0 && s->sign_i[i] != 0) {
                e[ne++] = fj_pwm_edge(h, s->duty[i], half) + td;
                e[ne++] = fj_pwm_edge(1 - h, s->duty_prev[i], half) - half + td;
                e[ne++] = td;
            }
            for (int q = 0; q < ne; ++q) {
                const double b = e[q] - t0;
                if (b > 0.0 && b < T_s) s->bp[nb++] = b;
            }
        }
        fj_sort_small(s->bp, nb);
        s->n_bp = nb;
        /* walk the pieces: leg states at their midpoints, transitions, mean voltages */
        double a = 0.0;
        int8_t prev[3];
        for (int i = 0; i < 3; ++i) v[i] = 0.0;
        for (int q = 0; q <= nb; ++q) {
            const double b = q < nb ? s->bp[q] : T_s;
            if (b <= a) continue;
            int8_t legs[3];
            fj_pwm_legs_at(p, c, s, k, T_s, 0.5 * (a + b), legs);
            for (int i = 0; i < 3; ++i) {
                if (q == 0 || a == 0.0) {
                    if (s->leg_valid && legs[i] != s->leg[i]) n_tr[i] += 1.0;
                    s->s[i] = legs[i];
                } else if (legs[i] != prev[i]) {
                    n_tr[i] += 1.0;
                }
                prev[i] = legs[i];
                v[i] += (b - a) * U0 * legs[i];
            }
            a = b;
        }
        for (int i = 0; i < 3; ++i) {
            v[i] /= T_s;
            s->leg[i] = prev[i];
        }
        s->leg_valid = 1;
    }
    o->n_tr = (int)(n_tr[0] + n_tr[1] + n_tr[2]);
    for (int i = 0; i < 3; ++i) s->v[i] = v[i];
    fjc_park(c_e, s_e, v[0], v[1], v[2], u_d, u_q);
    fj_inverter_losses(p, c, s, ip, n_tr, T_s, o);
}

/* ------------------------------------------------------------------ over-current protection (docs/task.md §4)
 * At t_k, before the drive's command is applied: the true phase currents i_k(t_k) against the rated peak i_peak.
 * Returns 1 when this sample's command is replaced by the zero vector (tripped, or clamped this sample); it keeps
 * the peak phase current, the samples over the rating and the trip's sample and current. Only when c->guard. */
static inline int fj_inverter_guard(const fj_inverter *p, fj_inverter_state *s, int64_t k, double c_e, double s_e,
                                    double i_d, double i_q) {
    const double m = fj_phase_peak(c_e, s_e, i_d, i_q);
    s->peak_i = m > s->peak_i ? m : s->peak_i;
    const int over = m > p->i_peak;
    s->n_over += over;
    if (p->protection == FJ_PROTECT_TRIP && over && !s->tripped) {
        s->tripped = 1;
        s->trip_k = k;
        s->trip_i = m;
    }
    const int block = s->tripped || (p->protection == FJ_PROTECT_CLAMP && over);
    s->n_blocked += block;
    return block;
}

/* PWM kinds, a blocked sample: every duty register at 0 from its start (all legs on the low rail: the zero vector;
 * no edge, so no dead-time effect); the drive's next update loads its duties again at the carrier's next load. */
static inline void fj_inverter_block_pwm(fj_inverter_state *s) {
    for (int i = 0; i < 3; ++i) s->duty[i] = s->duty_prev[i] = s->duty_next[i] = 0.0;
}

/* PWM exact: the dq voltage of the piece of the sample that contains tau (the leg states there, Park-transformed at
 * the angle of t_k like the switched inverter's). */
static inline void fj_inverter_voltage_at(const fj_inverter *p, const fj_inverter_coeffs *c,
                                          const fj_inverter_state *s, int64_t k, double T_s, double tau,
                                          double *u_d, double *u_q) {
    int8_t legs[3];
    fj_pwm_legs_at(p, c, s, k, T_s, tau, legs);
    fjc_park(s->cos_e, s->sin_e, p->U0 * legs[0], p->U0 * legs[1], p->U0 * legs[2], u_d, u_q);
}
#endif
