/* The plant's equations as static inline functions, shared by the public building blocks (fj_plant.c) and the
 * engine's hot path, so that the physics exists once and the engine can inline it.
 *
 * Hot-path rules kept here: no divisions by constant parameters (their inverses are derived once, by
 * fj_plant_init into fj_plant.c), no transcendental function whose argument the caller already has the sine/cosine
 * of, IEEE arithmetic only (no -ffast-math: the engine detects divergence through NaN/Inf propagation). Internal. */
#ifndef FJ_PLANT_IMPL_H
#define FJ_PLANT_IMPL_H
#include "fj_plant.h"
#include "fj_dyn_impl.h"
#include "fj_planar2_impl.h"
#include "fj_inverter_impl.h"
#include "fj_thermal_impl.h"
#include "fjc_transform_impl.h"

/* Motor-side rows of the mechanical derivative and its losses, after q_ddot (docs/model.md §3):
 *   J theta_ddot = gamma k_t i_q - k_omega theta_dot - tau,   dE_loss/dt = F q_dot + k_omega theta_dot^2 */
static inline void fj_motor_rows(const fj_plant_coeffs *p, int n, const double *x, const double *tau,
                                 const double *F, double *dx) {
    const double *qd = x + n, *thd = x + 3 * n, *iq = x + 5 * n;
    for (int i = 0; i < n; ++i) {
        dx[i] = qd[i];
        dx[2 * n + i] = thd[i];
        dx[3 * n + i] = (p->gkt[i] * iq[i] - p->k_om[i] * thd[i] - tau[i]) * p->inv_J[i];
        dx[7 * n + i] = F[i] * qd[i] + p->k_om[i] * thd[i] * thd[i];
    }
}

/* An ideal joint-torque source's motor rows (fj_plant_set_ideal): the motor side moves with the link,
 *   theta_dot' = q_ddot, theta' = theta_dot,   dE_loss/dt = F q_dot (no motor losses),
 * so theta - q and theta_dot - q_dot keep the values fj_plant_ideal_hold gave them at the sample's start. */
static inline void fj_ideal_rows(const fj_plant_coeffs *p, int n, const double *x, const double *F, double *dx) {
    for (int i = 0; i < n; ++i)
        if (p->ideal[i]) {
            dx[2 * n + i] = x[3 * n + i];
            dx[3 * n + i] = dx[n + i];
            dx[7 * n + i] = F[i] * x[n + i];
        }
}

/* At a sample's start, each ideal joint's motor side set so that its joint torque is tau_d[i] (the damping term is
 * zero: theta_dot = q_dot): theta = q + tau_d / k. */
static inline void fj_plant_ideal_hold(const fj_plant_coeffs *p, int n, double *x, const double *tau_d) {
    for (int i = 0; i < n; ++i)
        if (p->ideal[i]) {
            x[2 * n + i] = x[i] + tau_d[i] / p->k[i];
            x[3 * n + i] = x[n + i];
        }
}

/* Mechanical part of dx (rows q, q_dot, theta, theta_dot, and the friction + motor-viscous losses in row E_loss)
 * for the planar two-link arm (n = 2), with sin/cos of q1, q2 and tnh_i = tanh(q_dot_i / eps_c) given:
 *   tau = k (theta - q)
 *   M q_ddot + C q_dot + G + F = tau                                (§2)
 *   J theta_ddot = gamma k_t i_q - k_omega theta_dot - tau          (§3)
 *   dE_loss/dt = F q_dot + k_omega theta_dot^2   (copper loss: fj_elec_impl) */
static inline void fj_mech_planar2(const fj_plant_coeffs *p, const double *x, double s1, double c1, double s2,
                                   double c2, const double tnh[2], double *dx) {
    enum { n = 2 };
    const double *q = x, *qd = x + n, *th = x + 2 * n;
    double tau[n], F[n];
    for (int i = 0; i < n; ++i) tau[i] = p->k[i] * (th[i] - q[i]);
    F[0] = p->k_v[0] * qd[0] + p->k_c[0] * tnh[0];
    F[1] = p->k_v[1] * qd[1] + p->k_c[1] * tnh[1];
    fj_planar2_forward_cs(&p->arm2, s1, c1, s2, c2, qd, tau, F, dx + n);
    fj_motor_rows(p, n, x, tau, F, dx);
}

/* The same for any arm kind through its table entry (the generic path), with th_i = tanh(q_dot_i / eps_c) and, if
 * p->cs, sq_i = sin q_i, cq_i = cos q_i given (the engine derives them at the RK4 stages from those at the step's
 * start), and the joint damping of a spring-damper joint:
 *   tau = k (theta - q) + d (theta_dot - q_dot),   dE_loss/dt += d (theta_dot - q_dot)^2
 * (with d = 0 the added terms are exact zeros: the same tau as the undamped joint, bit for bit). */
static inline void fj_mech_generic_cs(const fj_plant_coeffs *p, const fj_arm *arm, int n, const double *x,
                                      const double *sq, const double *cq, const double *th, double *dx) {
    const double *q = x, *qd = x + n, *thp = x + 2 * n, *thd = x + 3 * n;
    double tau[FJ_MAX_JOINTS], F[FJ_MAX_JOINTS], dv[FJ_MAX_JOINTS];
    for (int i = 0; i < n; ++i) {
        dv[i] = thd[i] - qd[i];
        tau[i] = p->k[i] * (thp[i] - q[i]) + p->d[i] * dv[i];
        F[i] = p->k_v[i] * qd[i] + p->k_c[i] * th[i];
    }
    if (p->cs) fj_serial_forward_cs(arm, q, sq, cq, qd, tau, F, dx + n);
    else fj_arm_def_of(arm->kind)->forward(arm, q, qd, tau, F, dx + n);
    fj_motor_rows(p, n, x, tau, F, dx);
    for (int i = 0; i < n; ++i) dx[7 * n + i] += p->d[i] * dv[i] * dv[i];
    if (p->ideal_any) fj_ideal_rows(p, n, x, F, dx);
}

/* tanh(q_dot / eps_c) and (if p->cs) sin/cos of q at a state with nothing precomputed */
static inline void fj_mech_generic_pre(const fj_plant_coeffs *p, int n, const double *x, double *sq, double *cq,
                                       double *th) {
    for (int i = 0; i < n; ++i) th[i] = fj_tanh_sat(x[n + i] * p->inv_eps_c);
    if (p->cs)
        for (int i = 0; i < n; ++i) fj_sincos_rr(x[i], &sq[i], &cq[i]);
}

static inline void fj_mech_generic(const fj_plant_coeffs *p, const fj_arm *arm, int n, const double *x,
                                   double *dx) {
    double sq[FJ_MAX_JOINTS], cq[FJ_MAX_JOINTS], th[FJ_MAX_JOINTS];
    fj_mech_generic_pre(p, n, x, sq, cq, th);
    fj_mech_generic_cs(p, arm, n, x, sq, cq, th, dx);
}

/* The mechanical part at a state with nothing precomputed (start of a step, reset, building blocks), with the
 * coefficients p (the plant's own, pl->c, or those of a sample of a thermal run, fj_plant_coeffs_thermal). */
static inline void fj_mech_at_c(const fj_plant *pl, const fj_plant_coeffs *p, const double *x, double *dx) {
    const int n = pl->n;
    if (pl->arm.kind == FJ_ARM_PLANAR2 && !p->damped) {
        double s1, c1, s2, c2;
        fj_sincos_rr(x[0], &s1, &c1);
        fj_sincos_rr(x[1], &s2, &c2);
        const double th[2] = {fj_tanh_sat(x[2] * p->inv_eps_c), fj_tanh_sat(x[3] * p->inv_eps_c)};
        fj_mech_planar2(p, x, s1, c1, s2, c2, th, dx);
    } else {
        fj_mech_generic(p, &pl->arm, n, x, dx);
    }
}

static inline void fj_mech_at(const fj_plant *pl, const double *x, double *dx) { fj_mech_at_c(pl, &pl->c, x, dx); }

/* Joint j's coefficients at its motor's temperatures (docs/thermal.md §3): the resistance R(T_w) [ohm] in R15 and
 * RL, the torque constant k_t kappa in gkt and the flux lambda0 kappa in lamL. With R the nominal one and kappa = 1
 * these are fj_plant_init's values bit for bit. An ideal torque source's (fj_plant_set_ideal) stay as they are. */
static inline void fj_plant_coeffs_thermal(const fj_plant *pl, int j, double R, double kappa, fj_plant_coeffs *c) {
    if (c->ideal[j]) return;
    const fj_joint *jp = &pl->joint[j];
    c->R15[j] = 1.5 * R;
    c->RL[j] = R / jp->L;
    c->gkt[j] = jp->gamma * (pl->k_t[j] * kappa);
    c->lamL[j] = (jp->lambda0 * kappa) / jp->L;
}

/* The held dq voltages of one sample in the form the electrical derivative uses them:
 * u_d / L, u_q / L [A/s] and (3/2) u_d, (3/2) u_q [V]. */
typedef struct {
    double udL[FJ_MAX_JOINTS], uqL[FJ_MAX_JOINTS], ud15[FJ_MAX_JOINTS], uq15[FJ_MAX_JOINTS];
} fj_elec_in;

static inline void fj_elec_in_set(const fj_plant_coeffs *p, int n, const double *u_d, const double *u_q,
                                  fj_elec_in *e) {
    for (int i = 0; i < n; ++i) {
        e->udL[i] = u_d[i] * p->inv_L[i];
        e->uqL[i] = u_q[i] * p->inv_L[i];
        e->ud15[i] = 1.5 * u_d[i];
        e->uq15[i] = 1.5 * u_q[i];
    }
}

/* Electrical part of dx (§4) for n joints, dq voltages held, added after the mechanical part:
 *   L di_d/dt = u_d - R i_d + L omega_e i_q
 *   L di_q/dt = u_q - R i_q - L omega_e i_d - lambda0 omega_e,   omega_e = P gamma theta_dot
 *   dE_in/dt = (3/2)(u_d i_d + u_q i_q),  dE_loss/dt += (3/2) R (i_d^2 + i_q^2)   (amplitude-invariant dq)
 * (divided through by L with R/L and lambda0/L precomputed). */
static inline void fj_elec_impl(const fj_plant_coeffs *p, int n, const double *x, const fj_elec_in *u,
                                double *dx) {
    const double *thd = x + 3 * n, *id = x + 4 * n, *iq = x + 5 * n;
    for (int i = 0; i < n; ++i) {
        const double we = p->Pg[i] * thd[i];
        dx[4 * n + i] = (u->udL[i] - p->RL[i] * id[i]) + we * iq[i];
        dx[5 * n + i] = (u->uqL[i] - p->RL[i] * iq[i] - p->lamL[i] * we) - we * id[i];
        dx[6 * n + i] = u->ud15[i] * id[i] + u->uq15[i] * iq[i];
        dx[7 * n + i] += p->R15[i] * (id[i] * id[i] + iq[i] * iq[i]);
    }
}

/* docs/model.md §8 true signals at t_k: tau = k (theta - q), tau_dot = k (theta_dot - q_dot),
 * tau_ddot = k (theta_ddot - q_ddot) from the mechanical derivative xdot (independent of the voltages being chosen),
 * i_d, i_q, and theta_e = P gamma theta + theta_e0 with its cos/sin. A damped joint (d != 0) adds
 * d (theta_dot - q_dot) to tau and d (theta_ddot - q_ddot) to tau_dot; its tau_ddot leaves out d times the jerk
 * difference, which the state does not give (docs/serial.md). */
static inline void fj_measure_ideal_impl(const fj_plant *pl, const double *x, const double *xdot, int j,
                                         fjc_meas *meas, const int may_damp) {
    const int n = pl->n;
    const fj_joint *jp = &pl->joint[j];
    meas->tau = jp->k * (x[2 * n + j] - x[j]);
    meas->tau_dot = jp->k * (x[3 * n + j] - x[n + j]);
    meas->tau_ddot = jp->k * (xdot[3 * n + j] - xdot[n + j]);
    if (may_damp && jp->d != 0.0) { /* may_damp = 0: the caller knows every d is 0 (the planar fast path) */
        meas->tau += jp->d * (x[3 * n + j] - x[n + j]);
        meas->tau_dot += jp->d * (xdot[3 * n + j] - xdot[n + j]);
    }
    meas->i_d = x[4 * n + j];
    meas->i_q = x[5 * n + j];
    meas->theta_e = jp->P * jp->gamma * x[2 * n + j] + jp->theta_e0;
    fj_sincos_rr(meas->theta_e, &meas->sin_e, &meas->cos_e);
}

#endif
