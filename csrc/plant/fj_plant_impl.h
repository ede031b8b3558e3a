/* The plant's equations as static inline functions, shared by the public building blocks (fj_plant.c) and the
 * engine's hot path, so that the physics exists once and the engine can inline it.
 *
 * Hot-path rules kept here: no divisions by constant parameters (their inverses are derived once, in
 * fj_plant_consts_init, per run), no transcendental function whose argument the caller already has the sine/cosine
 * of, IEEE arithmetic only (no -ffast-math: the engine detects divergence through NaN/Inf propagation). Internal. */
#ifndef FJ_PLANT_IMPL_H
#define FJ_PLANT_IMPL_H
#include "fj_plant.h"
#include "fj_dyn_impl.h"
#include "fj_planar2.h"
#include "fjc_transform.h"

/* Constants of the arm and the joints (docs/model.md §2-4), derived from fj_plant once per run. */
typedef struct {
    fj_planar2_consts arm2;        /* FJ_ARM_PLANAR2 only */
    const fj_arm_def *arm_def;     /* the arm's table entry (generic path) */
    const fj_arm *arm;
    double k_v[FJ_MAX_JOINTS], k_c[FJ_MAX_JOINTS], inv_eps_c;
    double k[FJ_MAX_JOINTS];       /* stiffness [N m/rad] */
    double d[FJ_MAX_JOINTS];       /* joint damping [N m s/rad] */
    int damped;                    /* some d[i] != 0: the planar fast path (no damping term) does not apply */
    int cs;                        /* the generic path passes sin/cos of q to the arm (fj_arm_uses_cs) */
    double inv_J[FJ_MAX_JOINTS];   /* 1/J [1/(kg m^2)] */
    double gkt[FJ_MAX_JOINTS];     /* gamma k_t [N m/A] (link side) */
    double k_om[FJ_MAX_JOINTS];    /* k_omega [N m s/rad] */
    double R15[FJ_MAX_JOINTS];     /* (3/2) R [ohm] */
    double inv_L[FJ_MAX_JOINTS];   /* 1/L [1/H] */
    double Pg[FJ_MAX_JOINTS];      /* P gamma: omega_e = P gamma theta_dot [-] */
    double RL[FJ_MAX_JOINTS];      /* R / L [1/s] */
    double lamL[FJ_MAX_JOINTS];    /* lambda0 / L [Wb/H = A] */
} fj_plant_consts;

static inline void fj_plant_consts_init(const fj_plant *pl, fj_plant_consts *c) {
    const fj_arm *a = &pl->arm;
    c->arm = a;
    c->arm_def = fj_arm_def_of(a->kind);
    if (a->kind == FJ_ARM_PLANAR2) fj_planar2_consts_init(a, &c->arm2);
    else c->arm2 = (fj_planar2_consts){0.0, 0.0, 0.0, 0.0, 0.0};
    c->inv_eps_c = 1.0 / a->eps_c;
    c->damped = 0;
    c->cs = fj_arm_uses_cs(a);
    for (int i = 0; i < pl->n && i < FJ_MAX_JOINTS; ++i) {
        const fj_joint *jp = &pl->joint[i];
        c->k_v[i] = a->k_v[i];
        c->k_c[i] = a->k_c[i];
        c->k[i] = jp->k;
        c->d[i] = jp->d;
        c->damped |= jp->d != 0.0;
        c->inv_J[i] = 1.0 / jp->J;
        c->gkt[i] = jp->gamma * pl->k_t[i];
        c->k_om[i] = jp->k_omega;
        c->R15[i] = 1.5 * jp->R;
        c->inv_L[i] = 1.0 / jp->L;
        c->Pg[i] = jp->P * jp->gamma;
        c->RL[i] = jp->R / jp->L;
        c->lamL[i] = jp->lambda0 / jp->L;
    }
}

/* some joint has damping d != 0 (the planar fast path then does not apply) */
static inline int fj_plant_damped(const fj_plant *pl) {
    for (int i = 0; i < pl->n && i < FJ_MAX_JOINTS; ++i)
        if (pl->joint[i].d != 0.0) return 1;
    return 0;
}

/* Motor-side rows of the mechanical derivative and its losses, after q_ddot (docs/model.md §3):
 *   J theta_ddot = gamma k_t i_q - k_omega theta_dot - tau,   dE_loss/dt = F q_dot + k_omega theta_dot^2 */
static inline void fj_motor_rows(const fj_plant_consts *p, int n, const double *x, const double *tau,
                                 const double *F, double *dx) {
    const double *qd = x + n, *thd = x + 3 * n, *iq = x + 5 * n;
    for (int i = 0; i < n; ++i) {
        dx[i] = qd[i];
        dx[2 * n + i] = thd[i];
        dx[3 * n + i] = (p->gkt[i] * iq[i] - p->k_om[i] * thd[i] - tau[i]) * p->inv_J[i];
        dx[7 * n + i] = F[i] * qd[i] + p->k_om[i] * thd[i] * thd[i];
    }
}

/* Mechanical part of dx (rows q, q_dot, theta, theta_dot, and the friction + motor-viscous losses in row E_loss)
 * for the planar two-link arm (n = 2), with sin/cos of q1, q2 and tnh_i = tanh(q_dot_i / eps_c) given:
 *   tau = k (theta - q)
 *   M q_ddot + C q_dot + G + F = tau                                (§2)
 *   J theta_ddot = gamma k_t i_q - k_omega theta_dot - tau          (§3)
 *   dE_loss/dt = F q_dot + k_omega theta_dot^2   (copper loss: fj_elec_impl) */
static inline void fj_mech_planar2(const fj_plant_consts *p, const double *x, double s1, double c1, double s2,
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
static inline void fj_mech_generic_cs(const fj_plant_consts *p, int n, const double *x, const double *sq,
                                      const double *cq, const double *th, double *dx) {
    const double *q = x, *qd = x + n, *thp = x + 2 * n, *thd = x + 3 * n;
    double tau[FJ_MAX_JOINTS], F[FJ_MAX_JOINTS], dv[FJ_MAX_JOINTS];
    for (int i = 0; i < n; ++i) {
        dv[i] = thd[i] - qd[i];
        tau[i] = p->k[i] * (thp[i] - q[i]) + p->d[i] * dv[i];
        F[i] = p->k_v[i] * qd[i] + p->k_c[i] * th[i];
    }
    if (p->cs) fj_serial_forward_cs(p->arm, q, sq, cq, qd, tau, F, dx + n);
    else p->arm_def->forward(p->arm, q, qd, tau, F, dx + n);
    fj_motor_rows(p, n, x, tau, F, dx);
    for (int i = 0; i < n; ++i) dx[7 * n + i] += p->d[i] * dv[i] * dv[i];
}

/* tanh(q_dot / eps_c) and (if p->cs) sin/cos of q at a state with nothing precomputed */
static inline void fj_mech_generic_pre(const fj_plant_consts *p, int n, const double *x, double *sq, double *cq,
                                       double *th) {
    for (int i = 0; i < n; ++i) th[i] = fj_tanh_sat(x[n + i] * p->inv_eps_c);
    if (p->cs)
        for (int i = 0; i < n; ++i) fj_sincos_rr(x[i], &sq[i], &cq[i]);
}

static inline void fj_mech_generic(const fj_plant_consts *p, int n, const double *x, double *dx) {
    double sq[FJ_MAX_JOINTS], cq[FJ_MAX_JOINTS], th[FJ_MAX_JOINTS];
    fj_mech_generic_pre(p, n, x, sq, cq, th);
    fj_mech_generic_cs(p, n, x, sq, cq, th, dx);
}

/* The mechanical part at a state with nothing precomputed (start of a step, reset, building blocks). */
static inline void fj_mech_at(const fj_plant_consts *p, int n, const double *x, double *dx) {
    if (p->arm->kind == FJ_ARM_PLANAR2 && !p->damped) {
        double s1, c1, s2, c2;
        fj_sincos_rr(x[0], &s1, &c1);
        fj_sincos_rr(x[1], &s2, &c2);
        const double th[2] = {fj_tanh_sat(x[2] * p->inv_eps_c), fj_tanh_sat(x[3] * p->inv_eps_c)};
        fj_mech_planar2(p, x, s1, c1, s2, c2, th, dx);
    } else {
        fj_mech_generic(p, n, x, dx);
    }
}

/* The held dq voltages of one sample in the form the electrical derivative uses them:
 * u_d / L, u_q / L [A/s] and (3/2) u_d, (3/2) u_q [V]. */
typedef struct {
    double udL[FJ_MAX_JOINTS], uqL[FJ_MAX_JOINTS], ud15[FJ_MAX_JOINTS], uq15[FJ_MAX_JOINTS];
} fj_elec_in;

static inline void fj_elec_in_set(const fj_plant_consts *p, int n, const double *u_d, const double *u_q,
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
static inline void fj_elec_impl(const fj_plant_consts *p, int n, const double *x, const fj_elec_in *u,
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

/* Averaged inverter (docs/model.md §5): the switched inverter's six active vectors span a hexagon in the
 * alpha-beta plane with vertices of radius (4/3) U0 at angles j pi/3 (phase 1 along alpha). A commanded (u_d, u_q)
 * outside it is scaled radially onto its boundary. Hexagon: |u . n_j| <= (4/3) U0 cos(pi/6) for the edge normals
 * n_j at pi/6 + j pi/3. c, s: cos/sin of theta_e. Returns 1 if clipped. */
static inline int fj_avg_inverter_cs(double c, double s, double U0, double *u_d, double *u_q) {
    double ua, ub;
    fjc_inv_park(c, s, *u_d, *u_q, &ua, &ub);
    const double lim = (4.0 / 3.0) * U0 * FJC_SQRT3_2;
    /* edge normals at 30, 90, 150 degrees (the other three are their negatives) */
    const double p1 = fabs(FJC_SQRT3_2 * ua + 0.5 * ub);
    const double p2 = fabs(ub);
    const double p3 = fabs(-FJC_SQRT3_2 * ua + 0.5 * ub);
    double pmax = p1 > p2 ? p1 : p2;
    pmax = pmax > p3 ? pmax : p3;
    if (pmax <= lim) return 0;
    const double scale = lim / pmax;
    *u_d *= scale;
    *u_q *= scale;
    return 1;
}
#endif
