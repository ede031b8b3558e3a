/* flexjoint task layer (csrc/task/): the robot-level outer loop that runs on a robot's main computer at its own rate,
 * above the joints' torque loops (docs/task.md). From the measured link positions q and velocities q_dot it computes
 * every joint's torque reference tau_d, held between its updates:
 *
 *   tau_d = g(q) [gravity]  +  K (q_d - q) + D (q_dot_d - q_dot)  +  M(q_d) q_ddot_d + C(q_d, q_dot_d) q_dot_d [feedforward]
 *
 * (joint impedance with gravity compensation and, optionally, the computed-torque feed-forward: with it, a rigid arm
 * that starts on the motion and sees tau = tau_d follows it exactly). g, M, C come from the arm table's inverse
 * dynamics (fj_arm_inverse, the RNEA of a serial arm). The motion q_d(t) is a table of rows (q_d, q_dot_d,
 * q_ddot_d) at uniform times, interpolated by the quintic Hermite polynomial of each interval (so q_dot_d and
 * q_ddot_d are the exact derivatives of the interpolated q_d). Uses base/ and dyn/ only. cffi rules as in fj.h. */
#ifndef FJ_TASK_H
#define FJ_TASK_H

#include <stdint.h>
#include "fj_base.h"
#include "fj_dyn.h"

/* the outer loop's kind; FJ_OUTER_NONE (a zeroed struct): no outer loop, each joint tracks its own reference */
typedef enum {
    FJ_OUTER_NONE = 0,
    FJ_OUTER_IMPEDANCE = 1   /* joint impedance around the motion, gravity compensation and feed-forward optional */
} fj_outer_kind;

typedef struct {
    int kind;                  /* fj_outer_kind */
    int64_t every;             /* update every this many engine samples (>= 1): the rate 1 / (every T_s) */
    int gravity;               /* 1: add g(q), the gravity torque at the measured q */
    int feedforward;           /* 1: add M(q_d) q_ddot_d + C(q_d, q_dot_d) q_dot_d, the motion's rigid-body torque */
    double K[FJ_MAX_JOINTS];   /* joint stiffness of the impedance [N m/rad], finite >= 0 */
    double D[FJ_MAX_JOINTS];   /* joint damping of the impedance [N m s/rad], finite >= 0 */
    const double *motion;      /* n_motion rows of 3 n values (q_d [rad], q_dot_d [rad/s], q_ddot_d [rad/s^2]) at
                                * t0 + i dt, owned by the caller; before t0 and after the last row the first and last
                                * q_d are held at rest */
    int64_t n_motion;          /* rows, >= 1 */
    double t0, dt;             /* time of row 0 [s], row spacing [s] > 0 */
} fj_outer;

/* The outer loop's state: its output, held between updates, and a residual input added to it. */
typedef struct {
    double tau_d[FJ_MAX_JOINTS];   /* each joint's torque reference since the last update [N m] */
    int64_t n_updates;             /* updates done */
    double tau_res[FJ_MAX_JOINTS]; /* a residual torque added to each joint's tau_d at every update [N m]: the
                                    * caller's input (a learning agent's action, fj_env.h), 0 after fj_data_reset */
} fj_outer_state;

/* Validates the outer loop for the n-joint arm a (FJ_EARG with err naming "outer.<field>"); FJ_OUTER_NONE is
 * always valid. @pre fj_arm_init(a). */
fj_status fj_outer_check(const fj_outer *o, const fj_arm *a, int n, fj_error *err);
/* The motion at time t [s]: q_d, q_dot_d, q_ddot_d (n values each; the quintic Hermite interpolation above). */
void fj_outer_motion(const fj_outer *o, int n, double t, double *q_d, double *qd_d, double *qdd_d);
/* One update at time t from the measured q, q_dot (n values): s->tau_d (the law plus s->tau_res).
 * @pre fj_outer_check(o) == FJ_OK. */
void fj_outer_update(const fj_outer *o, const fj_arm *a, int n, double t, const double *q, const double *qd,
                     fj_outer_state *s);

#endif
