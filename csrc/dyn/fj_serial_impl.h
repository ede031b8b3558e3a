/* The serial arm's shared pieces (internal): 3-vectors, 3x3 matrices and the joint rotations used by every
 * algorithm of the serial kind (RNEA and CRBA in fj_serial_rnea.c, the ABA in fj_serial_aba.c, the checks and the
 * table entry in fj_serial.c). Conventions (docs/serial.md):
 *
 * Body i turns about joint i and hangs on body i-1 (body -1: the base). Every quantity of body i is expressed in
 * its own frame; spatial motion vectors are (omega, v) with v the velocity of the frame's origin, spatial forces
 * (n, f) with the moment n about the origin (Featherstone's convention, 3-vectors only, no 6x6 matrices but the
 * articulated inertias of the ABA). With E_i the rotation from the parent's coordinates to body i's and p_i the
 * joint's origin in the parent's frame:
 *   motion  X (w, v) = (E w, E (v + w x p)),      force  X^T (n, f) = (E^T n + p x E^T f, E^T f),
 *   body inertia I (w, v) = (Io w + mc x v, m v - mc x w)   (Io about the origin, mc the first moment),
 *   joint i's motion subspace S_i = (a_i, 0).
 * Gravity enters as the base's acceleration -g. No allocation, fixed-size stack arrays. */
#ifndef FJ_SERIAL_IMPL_H
#define FJ_SERIAL_IMPL_H
#include "fj_dyn_impl.h"

enum { N = FJ_MAX_JOINTS };


typedef struct {
    double x, y, z;
} v3;

static inline v3 mk(double x, double y, double z) { v3 r = {x, y, z}; return r; }
static inline v3 ld(const double *p) { return mk(p[0], p[1], p[2]); }
static inline v3 add(v3 a, v3 b) { return mk(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline v3 sub(v3 a, v3 b) { return mk(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline v3 scl(double s, v3 a) { return mk(s * a.x, s * a.y, s * a.z); }
static inline double dot(v3 a, v3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline v3 cross(v3 a, v3 b) { return mk(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x); }

/* 3x3 row-major matrices */
typedef struct {
    double m[9];
} m3;

static inline v3 mv(const m3 *A, v3 v) {
    const double *m = A->m;
    return mk(m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
              m[6] * v.x + m[7] * v.y + m[8] * v.z);
}
static inline v3 mtv(const m3 *A, v3 v) {
    const double *m = A->m;
    return mk(m[0] * v.x + m[3] * v.y + m[6] * v.z, m[1] * v.x + m[4] * v.y + m[7] * v.z,
              m[2] * v.x + m[5] * v.y + m[8] * v.z);
}
/* symmetric 3x3 stored as (xx, xy, xz, yy, yz, zz) */
static inline v3 sv(const double *S, v3 v) {
    return mk(S[0] * v.x + S[1] * v.y + S[2] * v.z, S[1] * v.x + S[3] * v.y + S[4] * v.z,
              S[2] * v.x + S[4] * v.y + S[5] * v.z);
}

/* E_i: rotation from the parent's coordinates to body i's, E = (R0 Rot(a, q))^T. */
static inline void joint_E_cs(const fj_arm *a, int i, double s, double c, m3 *E) {
    const double *R = a->R0[i];
    if (a->zaxis_[i]) {
        /* R0 Rz: columns c R0[:,0] + s R0[:,1], -s R0[:,0] + c R0[:,1], R0[:,2]; E's rows are those columns */
        for (int k = 0; k < 3; ++k) {
            const double r0 = R[3 * k], r1 = R[3 * k + 1];
            E->m[k] = c * r0 + s * r1;
            E->m[3 + k] = c * r1 - s * r0;
            E->m[6 + k] = R[3 * k + 2];
        }
        return;
    }
    /* Rodrigues: Rot = c 1 + s [a]x + (1 - c) a a^T */
    const double *ax = a->axis[i];
    const double t = 1.0 - c;
    const double x = ax[0], y = ax[1], z = ax[2];
    const double Q[9] = {c + t * x * x, t * x * y - s * z, t * x * z + s * y,
                         t * x * y + s * z, c + t * y * y, t * y * z - s * x,
                         t * x * z - s * y, t * y * z + s * x, c + t * z * z};
    /* E[r][k] = (R0 Q)[k][r] = sum_l R0[k][l] Q[l][r] */
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
            E->m[3 * r + k] = R[3 * k] * Q[r] + R[3 * k + 1] * Q[3 + r] + R[3 * k + 2] * Q[6 + r];
}

static inline void joint_E(const fj_arm *a, int i, double q, m3 *E) {
    double s, c;
    fj_sincos_rr(q, &s, &c);
    joint_E_cs(a, i, s, c, E);
}

/* sin and cos of q_i: given (sq, cq not NULL) or evaluated */
static inline void sc_of(const double *q, const double *sq, const double *cq, int i, double *s, double *c) {
    if (sq) *s = sq[i], *c = cq[i];
    else fj_sincos_rr(q[i], s, c);
}

/* ------------------------------------------------------------------ CRBA: M (n x n row-major) */
/* R S R^T for symmetric S (6 entries), R = E^T */
static inline void rot_sym(const m3 *E, const double *S, double *out) {
    /* columns of R^T ... compute T = S E (3x3), out = E^T T */
    double T[9];
    for (int r = 0; r < 3; ++r) {
        const v3 col = sv(S, mk(E->m[r], E->m[3 + r], E->m[6 + r])); /* S times column r of E */
        T[r] = col.x, T[3 + r] = col.y, T[6 + r] = col.z;
    }
    /* out = E^T T: out[i][j] = sum_k E[k][i] T[k][j] */
    const double *e = E->m;
    out[0] = e[0] * T[0] + e[3] * T[3] + e[6] * T[6];
    out[1] = e[0] * T[1] + e[3] * T[4] + e[6] * T[7];
    out[2] = e[0] * T[2] + e[3] * T[5] + e[6] * T[8];
    out[3] = e[1] * T[1] + e[4] * T[4] + e[7] * T[7];
    out[4] = e[1] * T[2] + e[4] * T[5] + e[7] * T[8];
    out[5] = e[2] * T[2] + e[5] * T[5] + e[8] * T[8];
}

/* ------------------------------------------------------------------ the algorithms (one file each) */
/* RNEA (fj_serial_rnea.c): tau = M(q) qdd + C(q, qd) qd + G(q) (G only if grav; qdd NULL: zero). */
void fj_serial_rnea(const fj_arm *a, const double *q, const double *qd, const double *qdd, int grav, double *tau);
/* CRBA (fj_serial_rnea.c): M(q), n x n row-major, and the joint rotations E it used. */
void fj_serial_crba(const fj_arm *a, const double *q, double *M, m3 *E);
#endif
