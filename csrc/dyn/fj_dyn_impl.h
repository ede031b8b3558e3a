/* The arm table (internal): one entry per fj_arm_kind, so that the engine dispatches on the kind once per run.
 * A new arm kind is a new source file in dyn/ that defines its entry, plus one line in fj_dyn.c's table. */
#ifndef FJ_DYN_IMPL_H
#define FJ_DYN_IMPL_H
#include "fj_dyn.h"
#include "fj_base_impl.h"
#include "fj_math_impl.h"
#include <stdio.h>

typedef struct {
    const char *name;
    /* parameter check of this kind (the friction fields are checked by fj_arm_check for every kind) */
    fj_status (*check)(const fj_arm *a, fj_error *err);
    /* M, C q_dot, G (no friction) */
    void (*terms)(const fj_arm *a, const double *q, const double *qd, double *M, double *Cqd, double *G);
    /* q_ddot = M^-1 (tau - C q_dot - G - F), the friction F given */
    void (*forward)(const fj_arm *a, const double *q, const double *qd, const double *tau, const double *F,
                    double *qdd);
    double (*potential)(const fj_arm *a, const double *q);
    /* derive the kind's internal fields after a successful check (NULL: none) */
    void (*prepare)(fj_arm *a);
    /* inverse dynamics tau = M qdd + C qd + (grav ? G : 0), no friction; qd, qdd given (zeros allowed); NULL: the
     * kind has none (fj_arm_inverse answers FJ_EKIND, an outer loop is refused on it) */
    void (*inverse)(const fj_arm *a, const double *q, const double *qd, const double *qdd, int grav, double *tau);
} fj_arm_def;

/* the arm table (fj_dyn.c), in fj_arm_kind order, and the entry of a kind (NULL if unknown) */
extern const fj_arm_def *const fj_arm_table[];
extern const int fj_arm_table_size;
static inline const fj_arm_def *fj_arm_def_of(int kind) {
    return (kind >= 0 && kind < fj_arm_table_size) ? fj_arm_table[kind] : 0;
}

extern const fj_arm_def fj_arm_planar2;
extern const fj_arm_def fj_arm_serial;
extern const fj_arm_def fj_arm_external;

/* FJ_ARM_SERIAL forward dynamics q_ddot = M^-1 (tau - C q_dot - G - F) by each algorithm (one file each): the ABA
 * for any axes and for every axis +z (fj_serial_aba.c), CRBA + RNEA + Cholesky (fj_serial_rnea.c). sq, cq: sin q_i,
 * cos q_i given (the engine derives them at its RK4 stages from those at the step's start, fj_sincos_near), or NULL
 * to evaluate them; the CRBA ignores them. */
void fj_serial_aba(const fj_arm *a, const double *q, const double *sq, const double *cq, const double *qd,
                   const double *tau, const double *F, double *qdd);
void fj_serial_aba_z(const fj_arm *a, const double *q, const double *sq, const double *cq, const double *qd,
                     const double *tau, const double *F, double *qdd);
void fj_serial_crba_forward(const fj_arm *a, const double *q, const double *qd, const double *tau, const double *F,
                            double *qdd);
/* The one dispatch of the serial arm's forward dynamics (the table's forward and the engine's n-joint path). */
static inline void fj_serial_forward_cs(const fj_arm *a, const double *q, const double *sq, const double *cq,
                                        const double *qd, const double *tau, const double *F, double *qdd) {
    if (a->algo == FJ_SERIAL_CRBA) fj_serial_crba_forward(a, q, qd, tau, F, qdd);
    else if (a->allz_) fj_serial_aba_z(a, q, sq, cq, qd, tau, F, qdd);
    else fj_serial_aba(a, q, sq, cq, qd, tau, F, qdd);
}
/* the arm's forward dynamics take sin/cos of q through fj_serial_forward_cs */
static inline int fj_arm_uses_cs(const fj_arm *a) { return a->kind == FJ_ARM_SERIAL && a->algo == FJ_SERIAL_ABA; }

/* Link friction F_i = k_v q_dot + k_c tanh(q_dot / eps_c)   [assumption: smooth Coulomb], th = tanh(q_dot/eps_c). */
static inline double fj_friction(const fj_arm *a, int i, double qd, double th) {
    return a->k_v[i] * qd + a->k_c[i] * th;
}

#endif
