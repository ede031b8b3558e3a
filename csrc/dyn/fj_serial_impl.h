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


#include "fj_inst_impl.h"
#include "fj_serial_ops_tpl_impl.h"

/* the scalar arm's rotation and sin/cos helpers (its structure and numbers are the same struct) */
static inline void joint_E_cs(const fj_arm *a, int i, double s, double c, m3 *E) { joint_E_cs2(a, a, i, s, c, E); }
static inline void joint_E(const fj_arm *a, int i, double q, m3 *E) { joint_E2(a, a, i, q, E); }

/* ------------------------------------------------------------------ the algorithms (one file each) */
/* RNEA (fj_serial_rnea.c): tau = M(q) qdd + C(q, qd) qd + G(q) (G only if grav; qdd NULL: zero). */
void fj_serial_rnea(const fj_arm *a, const double *q, const double *qd, const double *qdd, int grav, double *tau);
/* CRBA (fj_serial_rnea.c): M(q), n x n row-major, and the joint rotations E it used. */
void fj_serial_crba(const fj_arm *a, const double *q, double *M, m3 *E);
#endif
