/* Template (csrc/base/fj_inst_impl.h): the plant's equations (docs/model.md §2-4, §8) over the value type FJ_V.
 * Instantiated for double by fj_plant_impl.h (fj_motor_rows, fj_mech_planar2, ...: see there for the hot-path rules)
 * and for the batched lanes by the lane units of csrc/engine/lanes/. Needs the instance's fj_planar2_tpl_impl.h,
 * fjc_transform_tpl_impl.h, math helpers (FJ_VN(fj_sincos_rr), ...), the type FJ_VT(fj_arm_ctx) and the arm's
 * forward dynamics FJ_VN(fj_arm_forward_cs) (the scalar instance: the arm and its table entry). No include guard. */

/* Motor-side rows of the mechanical derivative and its losses, after q_ddot (docs/model.md §3):
 *   J theta_ddot = gamma k_t i_q - k_omega theta_dot - tau,   dE_loss/dt = F q_dot + k_omega theta_dot^2 */
static inline FJ_VINLINE void FJ_VN(fj_motor_rows)(const FJ_VT(fj_plant_coeffs) *p, int n, const FJ_V *x,
                                                   const FJ_V *tau, const FJ_V *F, FJ_V *dx) {
    const FJ_V *qd = x + n, *thd = x + 3 * n, *iq = x + 5 * n;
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
static inline FJ_VINLINE void FJ_VN(fj_mech_planar2)(const FJ_VT(fj_plant_coeffs) *p, const FJ_V *x, FJ_V s1, FJ_V c1,
                                                     FJ_V s2, FJ_V c2, const FJ_V tnh[2], FJ_V *dx) {
    enum { n = 2 };
    const FJ_V *q = x, *qd = x + n, *th = x + 2 * n;
    FJ_V tau[n], F[n];
    for (int i = 0; i < n; ++i) tau[i] = p->k[i] * (th[i] - q[i]);
    F[0] = p->k_v[0] * qd[0] + p->k_c[0] * tnh[0];
    F[1] = p->k_v[1] * qd[1] + p->k_c[1] * tnh[1];
    FJ_VN(fj_planar2_forward_cs)(&p->arm2, s1, c1, s2, c2, qd, tau, F, dx + n);
    FJ_VN(fj_motor_rows)(p, n, x, tau, F, dx);
}

/* The same for any arm kind through its table entry (the generic path), with th_i = tanh(q_dot_i / eps_c) and, if
 * p->cs, sq_i = sin q_i, cq_i = cos q_i given (the engine derives them at the RK4 stages from those at the step's
 * start), and the joint damping of a spring-damper joint:
 *   tau = k (theta - q) + d (theta_dot - q_dot),   dE_loss/dt += d (theta_dot - q_dot)^2
 * (with d = 0 the added terms are exact zeros: the same tau as the undamped joint, bit for bit). */
static inline FJ_VINLINE void FJ_VN(fj_mech_generic_cs)(const FJ_VT(fj_plant_coeffs) *p, const FJ_VT(fj_arm_ctx) *arm,
                                                        int n, const FJ_V *x, const FJ_V *sq, const FJ_V *cq,
                                                        const FJ_V *th, FJ_V *dx) {
    const FJ_V *q = x, *qd = x + n, *thp = x + 2 * n, *thd = x + 3 * n;
    FJ_V tau[FJ_MAX_JOINTS], F[FJ_MAX_JOINTS], dv[FJ_MAX_JOINTS];
    for (int i = 0; i < n; ++i) {
        dv[i] = thd[i] - qd[i];
        tau[i] = p->k[i] * (thp[i] - q[i]) + p->d[i] * dv[i];
        F[i] = p->k_v[i] * qd[i] + p->k_c[i] * th[i];
    }
    FJ_VN(fj_arm_forward_cs)(p, arm, q, sq, cq, qd, tau, F, dx + n);
    FJ_VN(fj_motor_rows)(p, n, x, tau, F, dx);
    for (int i = 0; i < n; ++i) dx[7 * n + i] += p->d[i] * dv[i] * dv[i];
    FJ_VSCALAR_ONLY(if (p->ideal_any) fj_ideal_rows(p, n, x, F, dx);) /* ideal drives run scalar (fj_batch_supports) */
}

/* tanh(q_dot / eps_c) and (if p->cs) sin/cos of q at a state with nothing precomputed */
static inline FJ_VINLINE void FJ_VN(fj_mech_generic_pre)(const FJ_VT(fj_plant_coeffs) *p, int n, const FJ_V *x,
                                                         FJ_V *sq, FJ_V *cq, FJ_V *th) {
    for (int i = 0; i < n; ++i) th[i] = FJ_VN(fj_tanh_sat)(x[n + i] * p->inv_eps_c);
    if (p->cs)
        for (int i = 0; i < n; ++i) FJ_VN(fj_sincos_rr)(x[i], &sq[i], &cq[i]);
}

/* The held dq voltages of one sample in the form the electrical derivative uses them:
 * u_d / L, u_q / L [A/s] and (3/2) u_d, (3/2) u_q [V]. */
typedef struct {
    FJ_V udL[FJ_MAX_JOINTS], uqL[FJ_MAX_JOINTS], ud15[FJ_MAX_JOINTS], uq15[FJ_MAX_JOINTS];
} FJ_VT(fj_elec_in);

static inline FJ_VINLINE void FJ_VN(fj_elec_in_set)(const FJ_VT(fj_plant_coeffs) *p, int n, const FJ_V *u_d,
                                                    const FJ_V *u_q, FJ_VT(fj_elec_in) *e) {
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
static inline FJ_VINLINE void FJ_VN(fj_elec_impl)(const FJ_VT(fj_plant_coeffs) *p, int n, const FJ_V *x,
                                       const FJ_VT(fj_elec_in) *u, FJ_V *dx) {
    const FJ_V *thd = x + 3 * n, *id = x + 4 * n, *iq = x + 5 * n;
    for (int i = 0; i < n; ++i) {
        const FJ_V we = p->Pg[i] * thd[i];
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
static inline FJ_VINLINE void FJ_VN(fj_measure_ideal_impl)(const FJ_VT(fj_plant) *pl, const FJ_V *x, const FJ_V *xdot,
                                                           int j, FJ_VT(fjc_meas) *meas, const int may_damp) {
    const int n = pl->n;
    const FJ_VT(fj_joint) *jp = &pl->joint[j];
    meas->tau = jp->k * (x[2 * n + j] - x[j]);
    meas->tau_dot = jp->k * (x[3 * n + j] - x[n + j]);
    meas->tau_ddot = jp->k * (xdot[3 * n + j] - xdot[n + j]);
    if (may_damp) { /* may_damp = 0: the caller knows every d is 0 (the planar fast path) */
        const FJ_VB damped = jp->d != 0.0;
        FJ_VWHERE(damped, meas->tau, meas->tau + jp->d * (x[3 * n + j] - x[n + j]));
        FJ_VWHERE(damped, meas->tau_dot, meas->tau_dot + jp->d * (xdot[3 * n + j] - xdot[n + j]));
    }
    meas->i_d = x[4 * n + j];
    meas->i_q = x[5 * n + j];
    meas->theta_e = jp->P * jp->gamma * x[2 * n + j] + jp->theta_e0;
    FJ_VN(fj_sincos_rr)(meas->theta_e, &meas->sin_e, &meas->cos_e);
}
