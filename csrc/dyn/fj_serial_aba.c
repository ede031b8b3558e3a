/* Arm kind FJ_ARM_SERIAL, forward dynamics by the articulated-body algorithm in three O(n) passes: the general form
 * (any axes) and the form for arms whose every axis is +z (what flexjoint.Arm.from_urdf gives, docs/serial.md §1).
 * Conventions in fj_serial_impl.h. */
#include "fj_serial_impl.h"

/* ------------------------------------------------------------------ ABA */
/* articulated inertia [A B; B^T C] (A, C symmetric, all stored full 3x3) and bias force (pn, pf) */
typedef struct {
    double A[9], B[9], C[9];
} art;

void fj_serial_aba(const fj_arm *a, const double *q, const double *sq, const double *cq, const double *qd,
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

void fj_serial_aba_z(const fj_arm *a, const double *q, const double *sq, const double *cq, const double *qd,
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
