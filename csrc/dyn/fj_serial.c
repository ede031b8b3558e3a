/* Arm kind FJ_ARM_SERIAL: a kinematic chain of n revolute joints with arbitrary axes (docs/serial.md).
 *
 * Body i turns about joint i and hangs on body i-1 (body -1: the base). Every quantity of body i is expressed in
 * its own frame; spatial motion vectors are (omega, v) with v the velocity of the frame's origin, spatial forces
 * (n, f) with the moment n about the origin (Featherstone's convention, 3-vectors only, no 6x6 matrices but the
 * articulated inertias of the ABA). With E_i the rotation from the parent's coordinates to body i's and p_i the
 * joint's origin in the parent's frame:
 *   motion  X (w, v) = (E w, E (v + w x p)),      force  X^T (n, f) = (E^T n + p x E^T f, E^T f),
 *   body inertia I (w, v) = (Io w + mc x v, m v - mc x w)   (Io about the origin, mc the first moment),
 *   joint i's motion subspace S_i = (a_i, 0).
 * The algorithms: RNEA (inverse dynamics, the bias C(q, q_dot) q_dot + G(q)), CRBA (M(q), composite inertias
 * carried down the chain), the ABA (forward dynamics in three O(n) passes) and, for comparison, forward dynamics by
 * CRBA + RNEA + Cholesky. Gravity enters as the base's acceleration -g. No allocation, fixed-size stack arrays. */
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

/* ------------------------------------------------------------------ RNEA: tau = M qdd + C qd + G (gravity if grav) */
static void rnea(const fj_arm *a, const double *q, const double *qd, const double *qdd, int grav, double *tau) {
    const int n = a->n;
    m3 E[N];
    v3 nn[N], ff[N];
    v3 w = mk(0, 0, 0), v = w, al = w;
    v3 acc = grav ? scl(-1.0, ld(a->gravity)) : w;
    for (int i = 0; i < n; ++i) {
        joint_E(a, i, q[i], &E[i]);
        const v3 p = ld(a->p0[i]), ax = ld(a->axis[i]);
        const v3 sqd = scl(qd[i], ax);
        const v3 wi = add(mv(&E[i], w), sqd);
        const v3 vi = mv(&E[i], add(v, cross(w, p)));
        const v3 ali = add(add(mv(&E[i], al), qdd ? scl(qdd[i], ax) : mk(0, 0, 0)), cross(wi, sqd));
        const v3 acci = add(mv(&E[i], add(acc, cross(al, p))), cross(vi, sqd));
        const v3 mc = ld(a->mc_[i]);
        const double m = a->mass[i];
        const double *Io = a->Io_[i];
        /* I a + v x* I v */
        const v3 nI = add(sv(Io, ali), cross(mc, acci));
        const v3 fI = sub(scl(m, acci), cross(mc, ali));
        const v3 nL = add(sv(Io, wi), cross(mc, vi));
        const v3 fL = sub(scl(m, vi), cross(mc, wi));
        nn[i] = add(nI, add(cross(wi, nL), cross(vi, fL)));
        ff[i] = add(fI, cross(wi, fL));
        w = wi, v = vi, al = ali, acc = acci;
    }
    for (int i = n - 1; i >= 0; --i) {
        tau[i] = dot(ld(a->axis[i]), nn[i]);
        if (i > 0) {
            const v3 fp = mtv(&E[i], ff[i]);
            nn[i - 1] = add(nn[i - 1], add(mtv(&E[i], nn[i]), cross(ld(a->p0[i]), fp)));
            ff[i - 1] = add(ff[i - 1], fp);
        }
    }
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

static void crba(const fj_arm *a, const double *q, double *M, m3 *E) {
    const int n = a->n;
    double m[N], Ic[N][6];
    v3 h[N];
    for (int i = 0; i < n; ++i) {
        joint_E(a, i, q[i], &E[i]);
        m[i] = a->mass[i];
        h[i] = ld(a->mc_[i]);
        for (int k = 0; k < 6; ++k) Ic[i][k] = a->Io_[i][k];
    }
    /* composite inertias, carried to the parent: m' = m, h' = R h + m p,
     * I' = R I R^T - (p h_r^T + h_r p^T) + 2 (h_r . p) 1 + m (|p|^2 1 - p p^T), h_r = R h */
    for (int i = n - 1; i > 0; --i) {
        const v3 p = ld(a->p0[i]);
        const v3 hr = mtv(&E[i], h[i]);
        double Ir[6];
        rot_sym(&E[i], Ic[i], Ir);
        const double mi = m[i], hp = dot(hr, p), pp = dot(p, p);
        const double dg = 2.0 * hp + mi * pp;
        Ic[i - 1][0] += Ir[0] - 2.0 * p.x * hr.x + dg - mi * p.x * p.x;
        Ic[i - 1][1] += Ir[1] - (p.x * hr.y + hr.x * p.y) - mi * p.x * p.y;
        Ic[i - 1][2] += Ir[2] - (p.x * hr.z + hr.x * p.z) - mi * p.x * p.z;
        Ic[i - 1][3] += Ir[3] - 2.0 * p.y * hr.y + dg - mi * p.y * p.y;
        Ic[i - 1][4] += Ir[4] - (p.y * hr.z + hr.y * p.z) - mi * p.y * p.z;
        Ic[i - 1][5] += Ir[5] - 2.0 * p.z * hr.z + dg - mi * p.z * p.z;
        h[i - 1] = add(h[i - 1], add(hr, scl(mi, p)));
        m[i - 1] += mi;
    }
    /* F = Ic_i S_i = (Io a, a x h), carried down the chain: M_ij = S_j . F_j */
    for (int i = n - 1; i >= 0; --i) {
        const v3 ax = ld(a->axis[i]);
        v3 fn = sv(Ic[i], ax), ff = cross(ax, h[i]);
        M[i * n + i] = dot(ax, fn);
        for (int j = i; j > 0; --j) {
            const v3 fp = mtv(&E[j], ff);
            fn = add(mtv(&E[j], fn), cross(ld(a->p0[j]), fp));
            ff = fp;
            const double mij = dot(ld(a->axis[j - 1]), fn);
            M[i * n + (j - 1)] = mij;
            M[(j - 1) * n + i] = mij;
        }
    }
}

/* ------------------------------------------------------------------ ABA */
/* articulated inertia [A B; B^T C] (A, C symmetric, all stored full 3x3) and bias force (pn, pf) */
typedef struct {
    double A[9], B[9], C[9];
} art;

static void aba(const fj_arm *a, const double *q, const double *sq, const double *cq, const double *qd,
                const double *tau, const double *F, double *qdd) {
    const int n = a->n;
    m3 E[N];
    art IA[N];
    v3 pn[N], pf[N], cw[N], cv[N], Ut[N], Ub[N];
    double D[N], u[N];
    /* pass 1: velocities, bias accelerations c = v x S qd, rigid inertias, bias forces v x* I v */
    v3 w = mk(0, 0, 0), v = w;
    for (int i = 0; i < n; ++i) {
        double si, ci;
        sc_of(q, sq, cq, i, &si, &ci);
        joint_E_cs(a, i, si, ci, &E[i]);
        const v3 p = ld(a->p0[i]), ax = ld(a->axis[i]);
        const v3 sqd = scl(qd[i], ax);
        const v3 wi = add(mv(&E[i], w), sqd);
        const v3 vi = mv(&E[i], add(v, cross(w, p)));
        cw[i] = cross(wi, sqd);
        cv[i] = cross(vi, sqd);
        const v3 mc = ld(a->mc_[i]);
        const double m = a->mass[i];
        const double *Io = a->Io_[i];
        const v3 nL = add(sv(Io, wi), cross(mc, vi));
        const v3 fL = sub(scl(m, vi), cross(mc, wi));
        pn[i] = add(cross(wi, nL), cross(vi, fL));
        pf[i] = cross(wi, fL);
        art *I = &IA[i];
        const double A[9] = {Io[0], Io[1], Io[2], Io[1], Io[3], Io[4], Io[2], Io[4], Io[5]};
        for (int k = 0; k < 9; ++k) I->A[k] = A[k];
        /* B = [mc]x, C = m 1 */
        I->B[0] = 0.0, I->B[1] = -mc.z, I->B[2] = mc.y;
        I->B[3] = mc.z, I->B[4] = 0.0, I->B[5] = -mc.x;
        I->B[6] = -mc.y, I->B[7] = mc.x, I->B[8] = 0.0;
        for (int k = 0; k < 9; ++k) I->C[k] = 0.0;
        I->C[0] = I->C[4] = I->C[8] = m;
        w = wi, v = vi;
    }
    /* pass 2: articulated inertias from the tip */
    for (int i = n - 1; i >= 0; --i) {
        art *I = &IA[i];
        const v3 ax = ld(a->axis[i]);
        /* U = IA S = (A a, B^T a) */
        const v3 ut = mk(I->A[0] * ax.x + I->A[1] * ax.y + I->A[2] * ax.z,
                         I->A[3] * ax.x + I->A[4] * ax.y + I->A[5] * ax.z,
                         I->A[6] * ax.x + I->A[7] * ax.y + I->A[8] * ax.z);
        const v3 ub = mk(I->B[0] * ax.x + I->B[3] * ax.y + I->B[6] * ax.z,
                         I->B[1] * ax.x + I->B[4] * ax.y + I->B[7] * ax.z,
                         I->B[2] * ax.x + I->B[5] * ax.y + I->B[8] * ax.z);
        Ut[i] = ut, Ub[i] = ub;
        D[i] = dot(ax, ut);
        u[i] = tau[i] - F[i] - dot(ax, pn[i]);
        if (i == 0) break;
        const double iD = 1.0 / D[i];
        /* Ia = IA - U U^T / D */
        const double U[6] = {ut.x, ut.y, ut.z, ub.x, ub.y, ub.z};
        double A[9], B[9], C[9];
        for (int r = 0; r < 3; ++r)
            for (int k = 0; k < 3; ++k) {
                A[3 * r + k] = I->A[3 * r + k] - U[r] * U[k] * iD;
                B[3 * r + k] = I->B[3 * r + k] - U[r] * U[3 + k] * iD;
                C[3 * r + k] = I->C[3 * r + k] - U[3 + r] * U[3 + k] * iD;
            }
        /* pa = pA + Ia c + U u / D */
        const double uD = u[i] * iD;
        const v3 c_w = cw[i], c_v = cv[i];
        v3 pan = add(pn[i], scl(uD, ut)), paf = add(pf[i], scl(uD, ub));
        pan = add(pan, mk(A[0] * c_w.x + A[1] * c_w.y + A[2] * c_w.z + B[0] * c_v.x + B[1] * c_v.y + B[2] * c_v.z,
                          A[3] * c_w.x + A[4] * c_w.y + A[5] * c_w.z + B[3] * c_v.x + B[4] * c_v.y + B[5] * c_v.z,
                          A[6] * c_w.x + A[7] * c_w.y + A[8] * c_w.z + B[6] * c_v.x + B[7] * c_v.y + B[8] * c_v.z));
        paf = add(paf, mk(B[0] * c_w.x + B[3] * c_w.y + B[6] * c_w.z + C[0] * c_v.x + C[1] * c_v.y + C[2] * c_v.z,
                          B[1] * c_w.x + B[4] * c_w.y + B[7] * c_w.z + C[3] * c_v.x + C[4] * c_v.y + C[5] * c_v.z,
                          B[2] * c_w.x + B[5] * c_w.y + B[8] * c_w.z + C[6] * c_v.x + C[7] * c_v.y + C[8] * c_v.z));
        /* to the parent: rotate the blocks (X' = R X R^T, R = E^T), then shift by p:
         *   B_p = B' + [p]x C',  A_p = A' + [p]x B'^T - B_p [p]x,  C_p = C' */
        const double *e = E[i].m;
        double Ar[9], Br[9], Cr[9], T[9];
#define ROT_(X, OUT)                                                                                               \
    for (int r = 0; r < 3; ++r)                                                                                    \
        for (int k = 0; k < 3; ++k) T[3 * r + k] = X[3 * r] * e[k] + X[3 * r + 1] * e[3 + k] + X[3 * r + 2] * e[6 + k]; \
    for (int r = 0; r < 3; ++r)                                                                                    \
        for (int k = 0; k < 3; ++k) OUT[3 * r + k] = e[r] * T[k] + e[3 + r] * T[3 + k] + e[6 + r] * T[6 + k];
        ROT_(A, Ar)
        ROT_(B, Br)
        ROT_(C, Cr)
#undef ROT_
        const v3 p = ld(a->p0[i]);
        double Bp[9], Ap[9];
        /* [p]x X: column k -> p x X[:, k] */
        for (int k = 0; k < 3; ++k) {
            const v3 cc = cross(p, mk(Cr[k], Cr[3 + k], Cr[6 + k]));
            Bp[k] = Br[k] + cc.x, Bp[3 + k] = Br[3 + k] + cc.y, Bp[6 + k] = Br[6 + k] + cc.z;
        }
        /* [p]x B'^T: column k of B'^T is row k of B' */
        for (int k = 0; k < 3; ++k) {
            const v3 cb = cross(p, mk(Br[3 * k], Br[3 * k + 1], Br[3 * k + 2]));
            Ap[k] = Ar[k] + cb.x, Ap[3 + k] = Ar[3 + k] + cb.y, Ap[6 + k] = Ar[6 + k] + cb.z;
        }
        /* - B_p [p]x: row r of B_p [p]x = (B_p[r,:] as a vector) x p ... (x^T [p]x = (x cross p)^T) */
        for (int r = 0; r < 3; ++r) {
            const v3 rb = cross(mk(Bp[3 * r], Bp[3 * r + 1], Bp[3 * r + 2]), p);
            Ap[3 * r] -= rb.x, Ap[3 * r + 1] -= rb.y, Ap[3 * r + 2] -= rb.z;
        }
        art *P = &IA[i - 1];
        for (int k = 0; k < 9; ++k) {
            P->A[k] += Ap[k];
            P->B[k] += Bp[k];
            P->C[k] += Cr[k];
        }
        const v3 fp = mtv(&E[i], paf);
        pn[i - 1] = add(pn[i - 1], add(mtv(&E[i], pan), cross(p, fp)));
        pf[i - 1] = add(pf[i - 1], fp);
    }
    /* pass 3: accelerations from the base (base acceleration -g) */
    v3 al = mk(0, 0, 0), acc = scl(-1.0, ld(a->gravity));
    for (int i = 0; i < n; ++i) {
        const v3 p = ld(a->p0[i]), ax = ld(a->axis[i]);
        const v3 aw = add(mv(&E[i], al), cw[i]);
        const v3 av = add(mv(&E[i], add(acc, cross(al, p))), cv[i]);
        qdd[i] = (u[i] - dot(Ut[i], aw) - dot(Ub[i], av)) / D[i];
        al = add(aw, scl(qdd[i], ax));
        acc = av;
    }
}

/* The ABA when every axis is +z (the form flexjoint.Arm.from_urdf gives, docs/serial.md §1): S = e_z, so U is a
 * column of the articulated inertia, D an entry, c has no z part; A and C kept as symmetric 3x3 (6 entries). The
 * same equations as aba(), fewer operations. */
typedef struct {
    double A[6], B[9], C[6];
} artz;

static const int SYM[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};

/* E^T X E for a general 3x3 X */
static inline void rot_gen(const m3 *E, const double *X, double *out) {
    const double *e = E->m;
    double T[9];
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) T[3 * r + k] = X[3 * r] * e[k] + X[3 * r + 1] * e[3 + k] + X[3 * r + 2] * e[6 + k];
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) out[3 * r + k] = e[r] * T[k] + e[3 + r] * T[3 + k] + e[6 + r] * T[6 + k];
}

/* The rotation E = Rz(q)^T R0^T of a z-axis joint. When R0 is a signed permutation (R0[r][perm[r]] = sg[r], exactly;
 * URDF frames turned by multiples of 90 degrees), E and its transforms are a 2D rotation plus index shuffles:
 *   E x = Rz^T (R0^T x),  E^T y = R0 (Rz y),  E^T X E = R0 (Rz X Rz^T) R0^T,  (R0 Y R0^T)[r][k] = sg_r sg_k Y[p_r][p_k]
 * (derived by prepare(): perm_, sg_, fastR_); otherwise the full matrix. */
typedef struct {
    int fast, code;
    double c, s;
    const int *perm;
    const double *sg;
    m3 E;
} jt;

#if defined(__GNUC__)
#define FJS_INLINE static inline __attribute__((always_inline))
#else
#define FJS_INLINE static inline
#endif

static inline void jt_init(const fj_arm *a, int i, double s, double c, jt *t) {
    t->fast = a->fastR_[i];
    if (!t->fast) {
        joint_E_cs(a, i, s, c, &t->E);
        return;
    }
    t->s = s, t->c = c;
    t->code = a->rcode_[i];
    t->perm = a->perm_[i];
    t->sg = a->sg_[i];
}

/* The shuffles for a permutation p and signs g. Called with literal p, g for the common R0 (rcode_: identity,
 * Rx(+-90 deg), the Panda's), so the compiler resolves the indices and the factors +-1 (exact: the same results
 * as with p, g read at run time), and with the arm's perm_, sg_ otherwise. */
FJS_INLINE v3 fwd_pm(double c, double s, v3 x, int p0, int p1, int p2, double g0, double g1, double g2) {
    double u[3];
    u[p0] = g0 * x.x, u[p1] = g1 * x.y, u[p2] = g2 * x.z;
    return mk(c * u[0] + s * u[1], c * u[1] - s * u[0], u[2]);
}

FJS_INLINE v3 bwd_pm(double c, double s, v3 y, int p0, int p1, int p2, double g0, double g1, double g2) {
    const double w[3] = {c * y.x - s * y.y, s * y.x + c * y.y, y.z};
    return mk(g0 * w[p0], g1 * w[p1], g2 * w[p2]);
}

FJS_INLINE void rot_gen_pm(double c, double s, const double *X, double *out, int p0, int p1, int p2, double g0,
                           double g1, double g2) {
    double M[9], Y[9];
    for (int k = 0; k < 3; ++k) { /* Rz X: rows 0 and 1 mixed */
        M[k] = c * X[k] - s * X[3 + k];
        M[3 + k] = s * X[k] + c * X[3 + k];
        M[6 + k] = X[6 + k];
    }
    for (int r = 0; r < 3; ++r) { /* (Rz X) Rz^T: columns 0 and 1 mixed */
        Y[3 * r] = c * M[3 * r] - s * M[3 * r + 1];
        Y[3 * r + 1] = s * M[3 * r] + c * M[3 * r + 1];
        Y[3 * r + 2] = M[3 * r + 2];
    }
    const int p[3] = {p0, p1, p2};
    const double g[3] = {g0, g1, g2};
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) out[3 * r + k] = g[r] * g[k] * Y[3 * p[r] + p[k]];
}

FJS_INLINE void rot_sym_pm(double c, double s, const double *S, double *out, int p0, int p1, int p2, double g0,
                           double g1, double g2) {
    const double cc = c * c, ss = s * s, cs = c * s;
    const double xx = cc * S[0] - 2.0 * cs * S[1] + ss * S[3];
    const double xy = cs * (S[0] - S[3]) + (cc - ss) * S[1];
    const double yy = ss * S[0] + 2.0 * cs * S[1] + cc * S[3];
    const double xz = c * S[2] - s * S[4], yz = s * S[2] + c * S[4];
    const double Y[9] = {xx, xy, xz, xy, yy, yz, xz, yz, S[5]};
    out[0] = Y[4 * p0];
    out[1] = g0 * g1 * Y[3 * p0 + p1];
    out[2] = g0 * g2 * Y[3 * p0 + p2];
    out[3] = Y[4 * p1];
    out[4] = g1 * g2 * Y[3 * p1 + p2];
    out[5] = Y[4 * p2];
}

/* dispatch on the joint's rcode_: OP(args..., p0, p1, p2, g0, g1, g2) */
#define JT_DISPATCH(t, CALL)                                                                                       \
    switch ((t)->code) {                                                                                           \
    case 1: CALL(0, 1, 2, 1.0, 1.0, 1.0); break;                                                                   \
    case 2: CALL(0, 2, 1, 1.0, -1.0, 1.0); break;                                                                  \
    case 3: CALL(0, 2, 1, 1.0, 1.0, -1.0); break;                                                                  \
    default: CALL((t)->perm[0], (t)->perm[1], (t)->perm[2], (t)->sg[0], (t)->sg[1], (t)->sg[2]); break;             \
    }

static inline v3 jt_fwd(const jt *t, v3 x) {
    if (!t->fast) return mv(&t->E, x);
    v3 r;
#define CALL_(...) r = fwd_pm(t->c, t->s, x, __VA_ARGS__)
    JT_DISPATCH(t, CALL_)
#undef CALL_
    return r;
}

static inline v3 jt_bwd(const jt *t, v3 y) {
    if (!t->fast) return mtv(&t->E, y);
    v3 r;
#define CALL_(...) r = bwd_pm(t->c, t->s, y, __VA_ARGS__)
    JT_DISPATCH(t, CALL_)
#undef CALL_
    return r;
}

/* E^T X E, X general 3x3 row-major */
static inline void jt_rot_gen(const jt *t, const double *X, double *out) {
    if (!t->fast) {
        rot_gen(&t->E, X, out);
        return;
    }
#define CALL_(...) rot_gen_pm(t->c, t->s, X, out, __VA_ARGS__)
    JT_DISPATCH(t, CALL_)
#undef CALL_
}

/* E^T S E, S symmetric (6 entries): Rz S Rz^T in closed form, then the shuffle */
static inline void jt_rot_sym(const jt *t, const double *S, double *out) {
    if (!t->fast) {
        rot_sym(&t->E, S, out);
        return;
    }
#define CALL_(...) rot_sym_pm(t->c, t->s, S, out, __VA_ARGS__)
    JT_DISPATCH(t, CALL_)
#undef CALL_
}

static void aba_z(const fj_arm *a, const double *q, const double *sq, const double *cq, const double *qd,
                  const double *tau, const double *F, double *qdd) {
    const int n = a->n;
    jt E[N];
    v3 pn[N], pf[N], cw[N], cv[N], Ut[N], Ub[N];
    double D[N], u[N];
    v3 w = mk(0, 0, 0), v = w;
    for (int i = 0; i < n; ++i) {
        double si, ci;
        sc_of(q, sq, cq, i, &si, &ci);
        jt_init(a, i, si, ci, &E[i]);
        const v3 p = ld(a->p0[i]);
        const double qdi = qd[i];
        v3 wi = jt_fwd(&E[i], w);
        wi.z += qdi;
        const v3 vi = jt_fwd(&E[i], add(v, cross(w, p)));
        cw[i] = mk(qdi * wi.y, -qdi * wi.x, 0.0);
        cv[i] = mk(qdi * vi.y, -qdi * vi.x, 0.0);
        const v3 mc = ld(a->mc_[i]);
        const double m = a->mass[i];
        const double *Io = a->Io_[i];
        const v3 nL = add(sv(Io, wi), cross(mc, vi));
        const v3 fL = sub(scl(m, vi), cross(mc, wi));
        pn[i] = add(cross(wi, nL), cross(vi, fL));
        pf[i] = cross(wi, fL);
        w = wi, v = vi;
    }
    /* pass 2: body i's articulated inertia = its rigid one (A = Io, B = [mc]x, C = m 1) + the child's contribution
     * ch (zero at the tip), formed here rather than stored in pass 1 and added to in memory (a chain: one child) */
    artz ch = {{0.0}, {0.0}, {0.0}};
    for (int i = n - 1; i >= 0; --i) {
        artz Iv;
        {
            const double *Io = a->Io_[i], *mc = a->mc_[i], m = a->mass[i];
            for (int k = 0; k < 6; ++k) Iv.A[k] = Io[k] + ch.A[k];
            const double Bi[9] = {0.0, -mc[2], mc[1], mc[2], 0.0, -mc[0], -mc[1], mc[0], 0.0};
            for (int k = 0; k < 9; ++k) Iv.B[k] = Bi[k] + ch.B[k];
            const double Ci[6] = {m, 0.0, 0.0, m, 0.0, m};
            for (int k = 0; k < 6; ++k) Iv.C[k] = Ci[k] + ch.C[k];
        }
        const artz *I = &Iv;
        const v3 ut = mk(I->A[2], I->A[4], I->A[5]);
        const v3 ub = mk(I->B[6], I->B[7], I->B[8]);
        Ut[i] = ut, Ub[i] = ub;
        D[i] = ut.z;
        u[i] = tau[i] - F[i] - pn[i].z;
        if (i == 0) break;
        const double iD = 1.0 / D[i];
        const double U[6] = {ut.x, ut.y, ut.z, ub.x, ub.y, ub.z};
        double A[6], B[9], C[6];
        for (int r = 0; r < 3; ++r)
            for (int k = r; k < 3; ++k) {
                A[SYM[r][k]] = I->A[SYM[r][k]] - U[r] * U[k] * iD;
                C[SYM[r][k]] = I->C[SYM[r][k]] - U[3 + r] * U[3 + k] * iD;
            }
        for (int r = 0; r < 3; ++r)
            for (int k = 0; k < 3; ++k) B[3 * r + k] = I->B[3 * r + k] - U[r] * U[3 + k] * iD;
        /* pa = pA + Ia c + U u / D  (c_z = 0) */
        const double uD = u[i] * iD;
        const double cwx = cw[i].x, cwy = cw[i].y, cvx = cv[i].x, cvy = cv[i].y;
        const v3 pan = mk(pn[i].x + uD * ut.x + A[0] * cwx + A[1] * cwy + B[0] * cvx + B[1] * cvy,
                          pn[i].y + uD * ut.y + A[1] * cwx + A[3] * cwy + B[3] * cvx + B[4] * cvy,
                          pn[i].z + uD * ut.z + A[2] * cwx + A[4] * cwy + B[6] * cvx + B[7] * cvy);
        const v3 paf = mk(pf[i].x + uD * ub.x + B[0] * cwx + B[3] * cwy + C[0] * cvx + C[1] * cvy,
                          pf[i].y + uD * ub.y + B[1] * cwx + B[4] * cwy + C[1] * cvx + C[3] * cvy,
                          pf[i].z + uD * ub.z + B[2] * cwx + B[5] * cwy + C[2] * cvx + C[4] * cvy);
        /* to the parent: rotate, then shift by p (as in aba()) */
        double Ar[6], Br[9], Cr[6];
        jt_rot_sym(&E[i], A, Ar);
        jt_rot_gen(&E[i], B, Br);
        jt_rot_sym(&E[i], C, Cr);
        const v3 p = ld(a->p0[i]);
        double Bp[9];
        for (int k = 0; k < 3; ++k) {
            const v3 cc = cross(p, mk(Cr[SYM[0][k]], Cr[SYM[1][k]], Cr[SYM[2][k]]));
            Bp[k] = Br[k] + cc.x, Bp[3 + k] = Br[3 + k] + cc.y, Bp[6 + k] = Br[6 + k] + cc.z;
        }
        /* A_p[r][k] = A'[r][k] + (p x B'[k, :])_r - (B_p[r, :] x p)_k, upper triangle */
        v3 pb[3], bp[3];
        for (int k = 0; k < 3; ++k) {
            pb[k] = cross(p, mk(Br[3 * k], Br[3 * k + 1], Br[3 * k + 2]));
            bp[k] = cross(mk(Bp[3 * k], Bp[3 * k + 1], Bp[3 * k + 2]), p);
        }
        const double pbr[3][3] = {{pb[0].x, pb[1].x, pb[2].x}, {pb[0].y, pb[1].y, pb[2].y},
                                  {pb[0].z, pb[1].z, pb[2].z}};
        const double bpr[3][3] = {{bp[0].x, bp[0].y, bp[0].z}, {bp[1].x, bp[1].y, bp[1].z},
                                  {bp[2].x, bp[2].y, bp[2].z}};
        for (int r = 0; r < 3; ++r)
            for (int k = r; k < 3; ++k) {
                ch.A[SYM[r][k]] = Ar[SYM[r][k]] + pbr[r][k] - bpr[r][k];
                ch.C[SYM[r][k]] = Cr[SYM[r][k]];
            }
        for (int k = 0; k < 9; ++k) ch.B[k] = Bp[k];
        const v3 fp = jt_bwd(&E[i], paf);
        pn[i - 1] = add(pn[i - 1], add(jt_bwd(&E[i], pan), cross(p, fp)));
        pf[i - 1] = add(pf[i - 1], fp);
    }
    v3 al = mk(0, 0, 0), acc = scl(-1.0, ld(a->gravity));
    for (int i = 0; i < n; ++i) {
        const v3 p = ld(a->p0[i]);
        const v3 aw = add(jt_fwd(&E[i], al), cw[i]);
        const v3 av = add(jt_fwd(&E[i], add(acc, cross(al, p))), cv[i]);
        qdd[i] = (u[i] - dot(Ut[i], aw) - dot(Ub[i], av)) / D[i];
        al = aw;
        al.z += qdd[i];
        acc = av;
    }
}

/* forward dynamics by CRBA + RNEA bias + Cholesky (M = L L^T) */
static void crba_forward(const fj_arm *a, const double *q, const double *qd, const double *tau, const double *F,
                         double *qdd) {
    const int n = a->n;
    double M[N * N], b[N];
    m3 E[N];
    crba(a, q, M, E);
    rnea(a, q, qd, NULL, 1, b);
    for (int i = 0; i < n; ++i) b[i] = tau[i] - F[i] - b[i];
    /* in-place Cholesky, lower triangle */
    for (int j = 0; j < n; ++j) {
        double d = M[j * n + j];
        for (int k = 0; k < j; ++k) d -= M[j * n + k] * M[j * n + k];
        d = sqrt(d);
        M[j * n + j] = d;
        const double id = 1.0 / d;
        for (int i = j + 1; i < n; ++i) {
            double s = M[i * n + j];
            for (int k = 0; k < j; ++k) s -= M[i * n + k] * M[j * n + k];
            M[i * n + j] = s * id;
        }
    }
    for (int i = 0; i < n; ++i) {
        double s = b[i];
        for (int k = 0; k < i; ++k) s -= M[i * n + k] * b[k];
        b[i] = s / M[i * n + i];
    }
    for (int i = n - 1; i >= 0; --i) {
        double s = b[i];
        for (int k = i + 1; k < n; ++k) s -= M[k * n + i] * qdd[k];
        qdd[i] = s / M[i * n + i];
    }
}

/* ------------------------------------------------------------------ the table entry */
static fj_status bad(fj_error *err, const char *what, int i, const char *range, double v) {
    char f[32];
    snprintf(f, sizeof f, "arm.%.12s[%d]", what, i);
    return fj_err_set(err, f, range, v);
}

static fj_status check(const fj_arm *a, fj_error *err) {
    if (a->algo != FJ_SERIAL_ABA && a->algo != FJ_SERIAL_CRBA)
        return fj_err_set(err, "arm.algo", "0 (ABA) or 1 (CRBA)", a->algo);
    for (int k = 0; k < 3; ++k)
        if (!isfinite(a->gravity[k])) return bad(err, "gravity", k, "finite", a->gravity[k]);
    for (int i = 0; i < a->n; ++i) {
        for (int k = 0; k < 9; ++k)
            if (!isfinite(a->R0[i][k])) return bad(err, "R0", i, "finite", a->R0[i][k]);
        /* R0 orthonormal with det +1 */
        const v3 c0 = mk(a->R0[i][0], a->R0[i][3], a->R0[i][6]), c1 = mk(a->R0[i][1], a->R0[i][4], a->R0[i][7]),
                 c2 = mk(a->R0[i][2], a->R0[i][5], a->R0[i][8]);
        const double orth = fabs(dot(c0, c0) - 1) + fabs(dot(c1, c1) - 1) + fabs(dot(c2, c2) - 1) +
                            fabs(dot(c0, c1)) + fabs(dot(c0, c2)) + fabs(dot(c1, c2)) +
                            fabs(dot(cross(c0, c1), c2) - 1);
        if (!(orth < 1e-9)) return bad(err, "R0", i, "a rotation matrix (orthonormal, det +1)", orth);
        for (int k = 0; k < 3; ++k) {
            if (!isfinite(a->p0[i][k])) return bad(err, "p0", i, "finite", a->p0[i][k]);
            if (!isfinite(a->com[i][k])) return bad(err, "com", i, "finite", a->com[i][k]);
        }
        const v3 ax = ld(a->axis[i]);
        if (!(fabs(dot(ax, ax) - 1.0) < 1e-12)) return bad(err, "axis", i, "a unit vector", sqrt(dot(ax, ax)));
        if (!(a->mass[i] > 0.0 && isfinite(a->mass[i]))) return bad(err, "mass", i, "a finite number > 0", a->mass[i]);
        const double *I = a->inertia[i];
        for (int k = 0; k < 6; ++k)
            if (!isfinite(I[k])) return bad(err, "inertia", i, "finite", I[k]);
        /* positive definite (Sylvester) and the triangle inequalities of principal moments */
        const double d1 = I[0], d2 = I[0] * I[3] - I[1] * I[1];
        const double d3 = I[0] * (I[3] * I[5] - I[4] * I[4]) - I[1] * (I[1] * I[5] - I[4] * I[2]) +
                          I[2] * (I[1] * I[4] - I[3] * I[2]);
        if (!(d1 > 0.0 && d2 > 0.0 && d3 > 0.0))
            return bad(err, "inertia", i, "positive definite", d3 <= 0.0 ? d3 : d2 <= 0.0 ? d2 : d1);
    }
    return FJ_OK;
}

/* derived: first moments, inertias about the body origins Io = Ic + m (|c|^2 1 - c c^T), the z-axis flags */
static void prepare(fj_arm *a) {
    a->allz_ = 1;
    for (int i = 0; i < a->n; ++i) {
        const double m = a->mass[i];
        const double *c = a->com[i], *I = a->inertia[i];
        const double cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        for (int k = 0; k < 3; ++k) a->mc_[i][k] = m * c[k];
        a->Io_[i][0] = I[0] + m * (cc - c[0] * c[0]);
        a->Io_[i][1] = I[1] - m * c[0] * c[1];
        a->Io_[i][2] = I[2] - m * c[0] * c[2];
        a->Io_[i][3] = I[3] + m * (cc - c[1] * c[1]);
        a->Io_[i][4] = I[4] - m * c[1] * c[2];
        a->Io_[i][5] = I[5] + m * (cc - c[2] * c[2]);
        a->zaxis_[i] = a->axis[i][0] == 0.0 && a->axis[i][1] == 0.0 && a->axis[i][2] == 1.0;
        a->allz_ &= a->zaxis_[i];
        /* R0 a signed permutation, exactly: one entry +-1 per row, the others 0 */
        int fast = 1;
        for (int r = 0; r < 3 && fast; ++r) {
            int ones = 0;
            for (int k = 0; k < 3; ++k) {
                const double v = a->R0[i][3 * r + k];
                if (v == 1.0 || v == -1.0) {
                    ++ones;
                    a->perm_[i][r] = k;
                    a->sg_[i][r] = v;
                } else if (v != 0.0) {
                    fast = 0;
                }
            }
            if (ones != 1) fast = 0;
        }
        a->fastR_[i] = fast && a->zaxis_[i];
        const int *pm = a->perm_[i];
        const double *sg = a->sg_[i];
        const int p021 = a->fastR_[i] && pm[0] == 0 && pm[1] == 2 && pm[2] == 1 && sg[0] == 1.0;
        a->rcode_[i] = !a->fastR_[i] ? 0
                       : (pm[0] == 0 && pm[1] == 1 && pm[2] == 2 && sg[0] == 1.0 && sg[1] == 1.0 && sg[2] == 1.0) ? 1
                       : (p021 && sg[1] == -1.0 && sg[2] == 1.0) ? 2
                       : (p021 && sg[1] == 1.0 && sg[2] == -1.0) ? 3 : 0;
    }
    a->ready = FJ_SERIAL_READY;
}

static void terms(const fj_arm *a, const double *q, const double *qd, double *M, double *Cqd, double *G) {
    m3 E[N];
    crba(a, q, M, E);
    double zero[N] = {0};
    rnea(a, q, zero, NULL, 1, G);
    rnea(a, q, qd, NULL, 0, Cqd);
}

static void forward(const fj_arm *a, const double *q, const double *qd, const double *tau, const double *F,
                    double *qdd) {
    if (a->algo == FJ_SERIAL_CRBA) crba_forward(a, q, qd, tau, F, qdd);
    else if (a->allz_) aba_z(a, q, NULL, NULL, qd, tau, F, qdd);
    else aba(a, q, NULL, NULL, qd, tau, F, qdd);
}

/* V = -sum_i m_i g . (p_i + R_i c_i), the bodies' poses in the base frame by forward kinematics */
static double potential(const fj_arm *a, const double *q) {
    double Rw[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    v3 pw = mk(0, 0, 0);
    const v3 g = ld(a->gravity);
    double V = 0.0;
    for (int i = 0; i < a->n; ++i) {
        m3 E;
        joint_E(a, i, q[i], &E);
        const m3 W = {{Rw[0], Rw[1], Rw[2], Rw[3], Rw[4], Rw[5], Rw[6], Rw[7], Rw[8]}};
        pw = add(pw, mv(&W, ld(a->p0[i])));
        /* R_w,i = R_w,p E^T */
        double Rn[9];
        for (int r = 0; r < 3; ++r)
            for (int k = 0; k < 3; ++k)
                Rn[3 * r + k] = Rw[3 * r] * E.m[3 * k] + Rw[3 * r + 1] * E.m[3 * k + 1] + Rw[3 * r + 2] * E.m[3 * k + 2];
        for (int k = 0; k < 9; ++k) Rw[k] = Rn[k];
        const m3 Wn = {{Rw[0], Rw[1], Rw[2], Rw[3], Rw[4], Rw[5], Rw[6], Rw[7], Rw[8]}};
        const v3 cw = add(pw, mv(&Wn, ld(a->com[i])));
        V -= a->mass[i] * dot(g, cw);
    }
    return V;
}

const fj_arm_def fj_arm_serial = {"serial", check, terms, forward, potential, prepare};

void fj_serial_forward_cs(const fj_arm *a, const double *q, const double *sq, const double *cq, const double *qd,
                          const double *tau, const double *F, double *qdd) {
    if (a->algo == FJ_SERIAL_CRBA) crba_forward(a, q, qd, tau, F, qdd);
    else if (a->allz_) aba_z(a, q, sq, cq, qd, tau, F, qdd);
    else aba(a, q, sq, cq, qd, tau, F, qdd);
}

/* Test/bench hooks (declared in tests and the bench, not public): forward dynamics by a chosen algorithm, and the
 * RNEA with q_ddot. */
void fj_serial_forward_algo(const fj_arm *a, int algo, const double *q, const double *qd, const double *tau,
                            double *qdd);
void fj_serial_forward_algo(const fj_arm *a, int algo, const double *q, const double *qd, const double *tau,
                            double *qdd) {
    double F[N] = {0};
    if (algo == FJ_SERIAL_CRBA) crba_forward(a, q, qd, tau, F, qdd);
    else if (a->allz_) aba_z(a, q, NULL, NULL, qd, tau, F, qdd);
    else aba(a, q, NULL, NULL, qd, tau, F, qdd);
}
void fj_serial_rnea(const fj_arm *a, const double *q, const double *qd, const double *qdd, double *tau);
void fj_serial_rnea(const fj_arm *a, const double *q, const double *qd, const double *qdd, double *tau) {
    rnea(a, q, qd, qdd, 1, tau);
}

/* Bench hook: n_calls forward dynamics by algorithm algo (2: the general ABA even if every axis is z), cycling through n_states states (q, qd, tau rows of n
 * values each, in qs), the results summed into *sink (so nothing is optimised away). One C call for many
 * evaluations: the caller's call overhead is amortised. */
void fj_serial_bench(const fj_arm *a, int algo, const double *qs, int64_t n_states, int64_t n_calls, double *sink);
void fj_serial_bench(const fj_arm *a, int algo, const double *qs, int64_t n_states, int64_t n_calls, double *sink) {
    const int n = a->n;
    double qdd[N], F[N] = {0}, s = 0.0;
    for (int64_t c = 0; c < n_calls; ++c) {
        const double *r = qs + (c % n_states) * 3 * n;
        if (algo == FJ_SERIAL_CRBA) crba_forward(a, r, r + n, r + 2 * n, F, qdd);
        else if (a->allz_ && algo != 2) aba_z(a, r, NULL, NULL, r + n, r + 2 * n, F, qdd);
        else aba(a, r, NULL, NULL, r + n, r + 2 * n, F, qdd);
        s += qdd[n - 1];
    }
    *sink = s;
}
