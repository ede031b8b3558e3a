/* The plant run backwards along a link motion (the static check, docs/check.md §2): from q(t), q_dot(t), q_ddot(t)
 * the joint torque through the rigid arm (its inverse dynamics, fj_arm_inverse, and the link friction), the motor
 * side through the spring and the gear (theta = q + tau / k, or the spring-damper's), the q current the motor needs
 * (rotor inertia, motor-side friction, k_t at the motor's temperature) and the dq voltage that current needs
 * (R(T_w) i + L di/dt + omega_e L i + back-EMF), field-oriented (i_d = 0). cffi rules as in fj.h. */
#ifndef FJ_STATIC_H
#define FJ_STATIC_H

#include <stdint.h>
#include "fj_base.h"
#include "fj_plant.h"

/* The values of one sample and joint of fj_static_motion's output, out[(k * FJ_STATIC_NVAR + var) * n + j]. */
typedef enum {
    FJ_STATIC_TAU = 0,     /* joint torque tau = M q_ddot + C q_dot + g + F(q_dot) [N m] */
    FJ_STATIC_TAU_DOT,     /* its rate [N m/s] */
    FJ_STATIC_THETA_DOT,   /* motor rate, link side [rad/s] */
    FJ_STATIC_THETA_DDOT,  /* motor acceleration, link side [rad/s^2] */
    FJ_STATIC_I_Q,         /* q current, (J theta_ddot + k_omega theta_dot + tau) / (gamma k_t kappa) [A] */
    FJ_STATIC_DI_Q,        /* its rate [A/s] */
    FJ_STATIC_U_D,         /* the d voltage it needs [V] */
    FJ_STATIC_U_Q,         /* the q voltage it needs [V] */
    FJ_STATIC_P_CU         /* the copper loss (3/2) R(T_w) i_q^2 [W] */
} fj_static_var;
#define FJ_STATIC_NVAR 9

/* N samples of a motion at spacing dt [s] (N >= 4): q, qd, qdd N x n row-major [rad, rad/s, rad/s^2]; T_w, T_h
 * N x n motor temperatures [C] (NULL: each motor at its T_ref, R and k_t nominal). Rates of tau and i_q by second
 * order finite differences on the grid; the spring-damper joint's deflection by the exact solution of
 * k delta + d delta_dot = tau with tau linear between samples, from delta = tau / k at the first sample.
 * @pre fj_plant_init(p). FJ_EARG with err naming the argument; FJ_EKIND for an arm without inverse dynamics. */
fj_status fj_static_motion(const fj_plant *p, int64_t N, double dt, const double *q, const double *qd,
                           const double *qdd, const double *T_w, const double *T_h, double *out, fj_error *err);
/* The dq voltage joint j's motor needs for currents i_d, i_q at motor rate theta_dot (N samples at spacing dt,
 * element k at [k * stride]; N >= 4), with R(T_w) and the flux lambda0 kappa(T_m) when T_w, T_h are given (NULL:
 * nominal): u_d = R i_d + L di_d/dt - omega_e L i_q, u_q = R i_q + L di_q/dt + omega_e L i_d + lambda0 omega_e
 * (docs/model.md §4), the rates by second order finite differences (i_d NULL: 0). Writes u_d[k * stride], u_q[k * stride]. */
fj_status fj_static_voltage(const fj_plant *p, int j, int64_t N, double dt, int64_t stride, const double *theta_dot,
                            const double *i_d, const double *i_q, const double *T_w, const double *T_h, double *u_d,
                            double *u_q, fj_error *err);

/* The voltage limit in the speed-torque plane (docs/check.md §3): at each steady motor rate theta_dot[k] [rad/s]
 * the largest and smallest joint torques [N m] the motor holds with |u_dq| <= u_lim [V], i_d = 0, di/dt = 0, at the
 * temperatures T_w, T_h [C] (NaN: nominal):
 *   (R i + lambda0 kappa omega_e)^2 + (L omega_e i)^2 = u_lim^2,   tau = gamma k_t kappa i - k_omega theta_dot;
 * NaN where no current fits (the back-EMF alone exceeds u_lim). */
fj_status fj_static_envelope(const fj_plant *p, int j, int64_t N, const double *theta_dot, double u_lim, double T_w,
                             double T_h, double *tau_max, double *tau_min, fj_error *err);

#endif
