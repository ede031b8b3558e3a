/* The plant run backwards along a link motion (fj_static.h, docs/check.md §2): the static check's physics. */
#include "fj_static.h"
#include "fj_plant_impl.h"
#include <stdio.h>

FJ_STATIC_ASSERT(FJ_STATIC_P_CU + 1 == FJ_STATIC_NVAR, fj_static_nvar_is_the_enum_count);

/* y'[k] of y[k * s], k = 0 .. N-1, by second order differences: central inside, one-sided at the ends */
static double d1(const double *y, int64_t s, int64_t N, int64_t k, double dt) {
    if (k == 0) return (-3.0 * y[0] + 4.0 * y[s] - y[2 * s]) / (2.0 * dt);
    if (k == N - 1) return (3.0 * y[k * s] - 4.0 * y[(k - 1) * s] + y[(k - 2) * s]) / (2.0 * dt);
    return (y[(k + 1) * s] - y[(k - 1) * s]) / (2.0 * dt);
}

static fj_status bad(fj_error *err, const char *f, const char *range, double v) { return fj_err_set(err, f, range, v); }

/* R(T_w) and kappa(T_m) of joint j at sample k (nominal without temperatures or without a network) */
static void at_temperature(const fj_plant *p, int j, const double *T_w, const double *T_h, int64_t idx, double *R,
                           double *kappa) {
    const fj_thermal *th = &p->thermal[j];
    *R = p->joint[j].R;
    *kappa = 1.0;
    if (!T_w || th->kind == FJ_THERMAL_NONE) return;
    *R = fj_thermal_R(th, p->joint[j].R, T_w[idx]);
    *kappa = fj_thermal_kappa(th, T_w[idx], T_h ? T_h[idx] : th->T_ambient);
}

/* The voltage equations of joint j over N samples: theta_dot, i_d (NULL: 0), i_q and u_d, u_q at [k * s], the
 * temperatures at [k * s_T] (docs/model.md §4 solved for the voltages):
 *   u_d = R i_d + L di_d/dt - L omega_e i_q,   u_q = R i_q + L di_q/dt + L omega_e i_d + lambda0 kappa omega_e */
static void voltages(const fj_plant *p, int j, int64_t N, double dt, int64_t s, const double *theta_dot,
                     const double *i_d, const double *i_q, int64_t s_T, const double *T_w, const double *T_h,
                     double *u_d, double *u_q) {
    const fj_joint *jp = &p->joint[j];
    for (int64_t k = 0; k < N; ++k) {
        const int64_t i = k * s;
        double R, kappa;
        at_temperature(p, j, T_w, T_h, k * s_T, &R, &kappa);
        const double we = jp->P * jp->gamma * theta_dot[i];
        const double id = i_d ? i_d[i] : 0.0, did = i_d ? d1(i_d, s, N, k, dt) : 0.0;
        u_d[i] = R * id + jp->L * did - jp->L * we * i_q[i];
        u_q[i] = R * i_q[i] + jp->L * d1(i_q, s, N, k, dt) + jp->L * we * id + jp->lambda0 * kappa * we;
    }
}

fj_status fj_static_voltage(const fj_plant *p, int j, int64_t N, double dt, int64_t stride, const double *theta_dot,
                            const double *i_d, const double *i_q, const double *T_w, const double *T_h, double *u_d,
                            double *u_q, fj_error *err) {
    if (!p || !theta_dot || !i_q || !u_d || !u_q) return bad(err, "fj_static_voltage (NULL argument)", NULL, 0);
    if (j < 0 || j >= p->n) return bad(err, "j", "0 .. n - 1", j);
    if (N < 4) return bad(err, "N", ">= 4 samples", (double)N);
    if (!(dt > 0.0 && isfinite(dt))) return bad(err, "dt", "a finite number > 0", dt);
    if (stride < 1) return bad(err, "stride", ">= 1", (double)stride);
    voltages(p, j, N, dt, stride, theta_dot, i_d, i_q, stride, T_w, T_h, u_d, u_q);
    return FJ_OK;
}

fj_status fj_static_motion(const fj_plant *p, int64_t N, double dt, const double *q, const double *qd,
                           const double *qdd, const double *T_w, const double *T_h, double *out, fj_error *err) {
    if (!p || !q || !qd || !qdd || !out) return bad(err, "fj_static_motion (NULL argument)", NULL, 0);
    if (N < 4) return bad(err, "N", ">= 4 samples", (double)N);
    if (!(dt > 0.0 && isfinite(dt))) return bad(err, "dt", "a finite number > 0", dt);
    const int n = p->n;
    const fj_arm *a = &p->arm;
    const int64_t S = (int64_t)FJ_STATIC_NVAR * n; /* one sample's block of out */
#define OUT(k, var, j) out[(int64_t)(k) * S + (int64_t)(var) * n + (j)]
    /* tau = M(q) q_ddot + C(q, q_dot) q_dot + g(q) + F(q_dot),  F = k_v q_dot + k_c tanh(q_dot / eps_c)
     * (docs/model.md §2; the rigid arm's inverse dynamics and the link friction the plant applies) */
    for (int64_t k = 0; k < N; ++k) {
        double tau[FJ_MAX_JOINTS];
        const fj_status st = fj_arm_inverse(a, q + k * n, qd + k * n, qdd + k * n, 1, tau);
        if (st != FJ_OK) {
            bad(err, "arm.kind (no inverse dynamics for the static check)", NULL, a->kind);
            return st;
        }
        for (int j = 0; j < n; ++j) {
            const double v = qd[k * n + j];
            OUT(k, FJ_STATIC_TAU, j) = tau[j] + a->k_v[j] * v + a->k_c[j] * fj_tanh_sat(v * p->c.inv_eps_c);
        }
    }
    for (int j = 0; j < n; ++j) {
        const fj_joint *jp = &p->joint[j];
        const double *tau = &OUT(0, FJ_STATIC_TAU, j);
        for (int64_t k = 0; k < N; ++k) OUT(k, FJ_STATIC_TAU_DOT, j) = d1(tau, S, N, k, dt);
        /* the spring (docs/model.md §3): tau = k delta + d delta_dot, delta = theta - q; d = 0: delta = tau / k. With
         * d > 0, over each interval with tau linear (slope m), a = k / d:
         *   delta(h) = tau(h)/k - m/(k a) + (delta(0) - tau(0)/k + m/(k a)) e^{-a h}
         * delta_dot = (tau - k delta) / d. theta_dot = q_dot + delta_dot, theta_ddot = q_ddot + delta_ddot. */
        double delta = tau[0] / jp->k;
        for (int64_t k = 0; k < N; ++k) {
            double ddelta;
            if (jp->d == 0.0) {
                ddelta = OUT(k, FJ_STATIC_TAU_DOT, j) / jp->k;
            } else {
                if (k > 0) {
                    const double A = jp->k / jp->d, m = (tau[k * S] - tau[(k - 1) * S]) / dt, r = m / (jp->k * A);
                    delta = tau[k * S] / jp->k - r + (delta - tau[(k - 1) * S] / jp->k + r) * exp(-A * dt);
                }
                ddelta = (tau[k * S] - jp->k * delta) / jp->d;
            }
            OUT(k, FJ_STATIC_THETA_DOT, j) = qd[k * n + j] + ddelta;
        }
        const double *thd = &OUT(0, FJ_STATIC_THETA_DOT, j);
        for (int64_t k = 0; k < N; ++k) OUT(k, FJ_STATIC_THETA_DDOT, j) = d1(thd, S, N, k, dt);
        /* the motor side (docs/model.md §3): J theta_ddot = gamma k_t kappa i_q - k_omega theta_dot - tau */
        for (int64_t k = 0; k < N; ++k) {
            double R, kappa;
            at_temperature(p, j, T_w, T_h, k * n + j, &R, &kappa);
            const double iq = (jp->J * OUT(k, FJ_STATIC_THETA_DDOT, j) + jp->k_omega * thd[k * S] + tau[k * S]) /
                              (jp->gamma * p->k_t[j] * kappa);
            OUT(k, FJ_STATIC_I_Q, j) = iq;
            OUT(k, FJ_STATIC_P_CU, j) = 1.5 * R * iq * iq;
        }
        const double *iq = &OUT(0, FJ_STATIC_I_Q, j);
        for (int64_t k = 0; k < N; ++k) OUT(k, FJ_STATIC_DI_Q, j) = d1(iq, S, N, k, dt);
    }
    /* the voltages the current needs (i_d = 0) */
    for (int j = 0; j < n; ++j)
        voltages(p, j, N, dt, S, &OUT(0, FJ_STATIC_THETA_DOT, j), NULL, &OUT(0, FJ_STATIC_I_Q, j), n, T_w ? T_w + j : NULL,
                 T_h ? T_h + j : NULL, &OUT(0, FJ_STATIC_U_D, j), &OUT(0, FJ_STATIC_U_Q, j));
#undef OUT
    return FJ_OK;
}

fj_status fj_static_envelope(const fj_plant *p, int j, int64_t N, const double *theta_dot, double u_lim, double T_w,
                             double T_h, double *tau_max, double *tau_min, fj_error *err) {
    if (!p || !theta_dot || !tau_max || !tau_min) return bad(err, "fj_static_envelope (NULL argument)", NULL, 0);
    if (j < 0 || j >= p->n) return bad(err, "j", "0 .. n - 1", j);
    if (!(u_lim > 0.0 && isfinite(u_lim))) return bad(err, "u_lim", "a finite number > 0", u_lim);
    const fj_joint *jp = &p->joint[j];
    double R = jp->R, kappa = 1.0;
    const double Tw[1] = {T_w}, Th[1] = {T_h};
    if (isfinite(T_w)) at_temperature(p, j, Tw, isfinite(T_h) ? Th : NULL, 0, &R, &kappa);
    const double lam = jp->lambda0 * kappa, gkt = jp->gamma * p->k_t[j] * kappa;
    for (int64_t k = 0; k < N; ++k) {
        /* (R^2 + L^2 w^2) i^2 + 2 R lam w i + lam^2 w^2 - u_lim^2 = 0, w = omega_e */
        const double w = jp->P * jp->gamma * theta_dot[k];
        const double a = R * R + jp->L * jp->L * w * w, b = R * lam * w, c = lam * lam * w * w - u_lim * u_lim;
        const double disc = b * b - a * c;
        if (!(disc >= 0.0) || !(a > 0.0)) {
            tau_max[k] = tau_min[k] = NAN;
            continue;
        }
        const double r = sqrt(disc);
        const double i_hi = (-b + r) / a, i_lo = (-b - r) / a;
        tau_max[k] = gkt * i_hi - jp->k_omega * theta_dot[k];
        tau_min[k] = gkt * i_lo - jp->k_omega * theta_dot[k];
    }
    return FJ_OK;
}
