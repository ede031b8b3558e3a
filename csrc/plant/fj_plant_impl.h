/* The plant's equations as static inline functions, shared by the public building blocks (fj_plant.c) and the
 * engine's hot path, so that the physics exists once and the engine can inline it.
 *
 * The equations are the template fj_plant_tpl_impl.h, instantiated here for double and, for the batched lanes
 * (docs/batch.md), by the lane units of csrc/engine/lanes/. Hot-path rules kept here: no divisions by constant
 * parameters (their inverses are derived once, by fj_plant_init into fj_plant.c), no transcendental function whose
 * argument the caller already has the sine/cosine of, IEEE arithmetic only (no -ffast-math: the engine detects
 * divergence through NaN/Inf propagation). Internal. */
#ifndef FJ_PLANT_IMPL_H
#define FJ_PLANT_IMPL_H
#include "fj_plant.h"
#include "fj_dyn_impl.h"
#include "fj_planar2_impl.h"
#include "fj_inverter_impl.h"
#include "fj_thermal_impl.h"
#include "fjc_transform_impl.h"

/* the arm behind the n-joint path: the arm itself (its forward dynamics through the one serial dispatch, or the arm
 * table's entry of its kind); the lanes' instance has its own */
typedef fj_arm fj_arm_ctx;
static inline void fj_arm_forward_cs(const fj_plant_coeffs *p, const fj_arm *arm, const double *q, const double *sq,
                                     const double *cq, const double *qd, const double *tau, const double *F,
                                     double *qdd) {
    if (p->cs) fj_serial_forward_cs(arm, q, sq, cq, qd, tau, F, qdd);
    else fj_arm_def_of(arm->kind)->forward(arm, q, qd, tau, F, qdd);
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

#include "fj_inst_impl.h"
#include "fj_plant_tpl_impl.h"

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
 * these are fj_plant_init's values bit for bit. An ideal torque source's (fj_plant_set_ideal) stay as they are. The
 * batched lanes copy these four fields into a lane's parameters (fj_batch.c, lane_thermal_coeffs): a field added
 * here goes there too. */
static inline void fj_plant_coeffs_thermal(const fj_plant *pl, int j, double R, double kappa, fj_plant_coeffs *c) {
    if (c->ideal[j]) return;
    const fj_joint *jp = &pl->joint[j];
    c->R15[j] = 1.5 * R;
    c->RL[j] = R / jp->L;
    c->gkt[j] = jp->gamma * (pl->k_t[j] * kappa);
    c->lamL[j] = (jp->lambda0 * kappa) / jp->L;
}

#endif
