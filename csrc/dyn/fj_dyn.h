/* flexjoint rigid-body dynamics (csrc/dyn/): the arm interface, link side only (no motors, no electrics).
 *
 *   M(q) q_ddot + C(q, q_dot) q_dot + G(q) + F(q_dot) = tau        (docs/model.md §2)
 *
 * An arm is a kind plus its parameters; each kind is one source file in dyn/ and one entry of the arm table
 * (fj_dyn.c). The status codes and the error report are the base layer's (fj_base.h). cffi rules as in fj.h. */
#ifndef FJ_DYN_H
#define FJ_DYN_H

#include "fj_base.h"

#define FJ_SERIAL_READY 1936028268

/* ------------------------------------------------------------------ arms */
typedef enum {
    FJ_ARM_PLANAR2 = 0, /* planar two-link arm, point masses at the distal link ends (fj_planar2.c) */
    FJ_ARM_SERIAL = 1,  /* kinematic chain of revolute joints with arbitrary axes, rigid bodies (fj_serial.c) */
    FJ_ARM_EXTERNAL = 2 /* the link side of another model: q_ddot = qdd_ext, held over an fj_step call (fj_external.c) */
} fj_arm_kind;

/* FJ_ARM_SERIAL forward dynamics algorithm (docs/serial.md: the measured comparison) */
typedef enum {
    FJ_SERIAL_ABA = 0,  /* articulated-body algorithm, O(n) */
    FJ_SERIAL_CRBA = 1  /* composite-rigid-body M + RNEA bias + Cholesky solve */
} fj_serial_algo;

typedef struct {
    int kind;                     /* fj_arm_kind */
    int n;                        /* number of joints (2 for FJ_ARM_PLANAR2) */
    /* FJ_ARM_PLANAR2 */
    double M1, M2;                /* point masses at the distal ends of link 1, 2 [kg] */
    double L1, L2;                /* link lengths [m] */
    double g;                     /* gravity [m/s^2], acting in the plane, angles from the horizontal */
    /* FJ_ARM_SERIAL: body i (0 .. n-1) turns about joint i; its parent is body i-1, body -1 the base (world).
     * Joint i's frame in its parent's frame at q_i = 0: rotation R0[i] (row-major, columns = the joint frame's axes)
     * and origin p0[i]; body i's frame = joint i's frame rotated by q_i about axis[i] (unit, joint frame). Fixed
     * joints are folded into their parent body before (Python: flexjoint.Arm.from_urdf). */
    double R0[FJ_MAX_JOINTS][9];  /* rotation of joint i's frame in the parent body's frame [-] */
    double p0[FJ_MAX_JOINTS][3];  /* origin of joint i's frame in the parent body's frame [m] */
    double axis[FJ_MAX_JOINTS][3];/* unit rotation axis of joint i, in its frame [-] */
    double mass[FJ_MAX_JOINTS];   /* mass of body i [kg] */
    double com[FJ_MAX_JOINTS][3]; /* centre of mass of body i, body frame [m] */
    double inertia[FJ_MAX_JOINTS][6]; /* rotational inertia about the com, body frame: xx, xy, xz, yy, yz, zz [kg m^2] */
    double gravity[3];            /* gravity in the base frame [m/s^2], e.g. (0, 0, -9.81) */
    int algo;                     /* fj_serial_algo */
    /* FJ_ARM_SERIAL, derived by fj_arm_init, do not set */
    int ready;                    /* FJ_SERIAL_READY after fj_arm_init */
    double mc_[FJ_MAX_JOINTS][3]; /* first moment m c [kg m] */
    double Io_[FJ_MAX_JOINTS][6]; /* rotational inertia about the body frame's origin (xx, xy, xz, yy, yz, zz) */
    int zaxis_[FJ_MAX_JOINTS];    /* axis[i] == (0, 0, 1) exactly: the rotation's fast form */
    int allz_;                    /* every axis is (0, 0, 1): the ABA's fast form */
    int fastR_[FJ_MAX_JOINTS];    /* z axis and R0[i] a signed permutation (exactly): rotations by index shuffles */
    int perm_[FJ_MAX_JOINTS][3];  /* R0[i][r][perm_[i][r]] = sg_[i][r] */
    double sg_[FJ_MAX_JOINTS][3];
    /* every kind: link friction F_i = k_v,i q_dot_i + k_c,i tanh(q_dot_i / eps_c) */
    double k_v[FJ_MAX_JOINTS];    /* viscous link friction [N m s/rad] */
    double k_c[FJ_MAX_JOINTS];    /* Coulomb link friction [N m] */
    double eps_c;                 /* smoothing rate of tanh Coulomb friction [rad/s] */
    /* FJ_ARM_SERIAL, derived by fj_arm_init, do not set: the signed permutation R0[i] of a fastR_ joint by name,
     * for shuffles with the indices and signs known at compile time (0: other, 1: identity, 2: R0 = Rx(+90 deg),
     * 3: R0 = Rx(-90 deg)) */
    int rcode_[FJ_MAX_JOINTS];
    /* FJ_ARM_EXTERNAL: the link accelerations held over the next fj_step call [rad/s^2], set by the caller between
     * calls (with q, q_dot in fj_data.x), like fj_data.ref_ext */
    double qdd_ext[FJ_MAX_JOINTS];
} fj_arm;

/* FJ_ARM_PLANAR2, derived once per model (fj_planar2_impl.h): h = L1 L2 M2, m22 = L2^2 M2,
 * m11_0 = L1^2 (M1 + M2) + m22, g1 = L1 (M1 + M2) g, g2 = L2 M2 g */
typedef struct {
    double h, m22, m11_0, g1, g2;
} fj_planar2_consts;

/* Validates the arm's parameters for its kind (FJ_EKIND for an unknown kind, FJ_EARG with err naming the field). */
fj_status fj_arm_check(const fj_arm *a, fj_error *err);
/* fj_arm_check, then derives the kind's internal fields (FJ_ARM_SERIAL: needed before the functions below). */
fj_status fj_arm_init(fj_arm *a, fj_error *err);
/* M (n x n, row-major), C(q, q_dot) q_dot, G(q) and the friction F(q_dot), for the arm's kind. */
fj_status fj_arm_terms(const fj_arm *a, const double *q, const double *qd, double *M, double *Cqd, double *G,
                       double *F);
/* Gravity potential V(q) [J]. */
double fj_arm_potential(const fj_arm *a, const double *q);
/* q_ddot = M(q)^-1 (tau - C(q, q_dot) q_dot - G(q) - F(q_dot)). FJ_EINIT for a serial arm not through fj_arm_init. */
fj_status fj_arm_forward(const fj_arm *a, const double *q, const double *qd, const double *tau, double *qdd);
/* Inverse dynamics of the rigid arm, no friction: tau = M(q) q_ddot + C(q, q_dot) q_dot + G(q), the G term only if
 * grav != 0 (grav = 1, q_dot = q_ddot = 0: the gravity torque g(q); grav = 0: the computed-torque feed-forward
 * without gravity). q_dot or q_ddot NULL: zero. The serial arm's is the RNEA (fj_serial_rnea.c), the planar arm's
 * its M, C, G. FJ_EINIT for a serial arm not through fj_arm_init. */
fj_status fj_arm_inverse(const fj_arm *a, const double *q, const double *qd, const double *qdd, int grav,
                         double *tau);

#endif
