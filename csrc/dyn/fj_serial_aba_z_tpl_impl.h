/* Template (csrc/base/fj_inst_impl.h): the ABA for a serial arm whose every axis is +z over the value type FJ_V
 * (fj_serial_aba.c has the general ABA; conventions in fj_serial_impl.h). Instantiated for double by
 * fj_serial_aba.c (fj_serial_aba_z) and for the batched lanes by csrc/engine/lanes/fj_aba_lanes.c, after the same
 * instance of fj_serial_ops_tpl_impl.h. The arm comes twice: its structure (as: n, the axis and rotation codes,
 * always a scalar arm) and its numbers (a: masses, inertias, frames, gravity; the lanes' image of the arm); the
 * structure is read through FJ_AS, which the scalar instance defines as a (one pointer for both: the code of the
 * scalar ABA is the same as with one parameter). No include guard. */
#ifndef FJ_AS
#define FJ_AS as
#endif

/* The ABA when every axis is +z (the form flexjoint.Arm.from_urdf gives, docs/serial.md §1): S = e_z, so U is a
 * column of the articulated inertia, D an entry, c has no z part; A and C kept as symmetric 3x3 (6 entries). The
 * same equations as aba(), fewer operations. */
typedef struct {
    FJ_V A[6], B[9], C[6];
} artz;

static const int SYM[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};

/* E^T X E for a general 3x3 X */
static inline FJ_VINLINE void rot_gen(const m3 *E, const FJ_V *X, FJ_V *out) {
    const FJ_V *e = E->m;
    FJ_V T[9];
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
    FJ_V c, s;
    const int *perm;
    const double *sg;
    m3 E;
} jt;

#if defined(__GNUC__)
#define FJS_INLINE static inline __attribute__((always_inline))
#else
#define FJS_INLINE static inline
#endif

static inline FJ_VINLINE void jt_init(const fj_arm *as, const FJ_VT(fj_arm) *a, int i, FJ_V s, FJ_V c, jt *t) {
    (void)as;
    t->fast = FJ_AS->fastR_[i];
    if (!t->fast) {
        joint_E_cs2(FJ_AS, a, i, s, c, &t->E);
        return;
    }
    t->s = s, t->c = c;
    t->code = FJ_AS->rcode_[i];
    t->perm = FJ_AS->perm_[i];
    t->sg = FJ_AS->sg_[i];
}

/* The shuffles for a permutation p and signs g. Called with literal p, g for the common R0 (rcode_: identity,
 * Rx(+-90 deg), the Panda's), so the compiler resolves the indices and the factors +-1 (exact: the same results
 * as with p, g read at run time), and with the arm's perm_, sg_ otherwise. */
FJS_INLINE v3 fwd_pm(FJ_V c, FJ_V s, v3 x, int p0, int p1, int p2, double g0, double g1, double g2) {
    FJ_V u[3];
    u[p0] = g0 * x.x, u[p1] = g1 * x.y, u[p2] = g2 * x.z;
    return mk(c * u[0] + s * u[1], c * u[1] - s * u[0], u[2]);
}

FJS_INLINE v3 bwd_pm(FJ_V c, FJ_V s, v3 y, int p0, int p1, int p2, double g0, double g1, double g2) {
    const FJ_V w[3] = {c * y.x - s * y.y, s * y.x + c * y.y, y.z};
    return mk(g0 * w[p0], g1 * w[p1], g2 * w[p2]);
}

FJS_INLINE void rot_gen_pm(FJ_V c, FJ_V s, const FJ_V *X, FJ_V *out, int p0, int p1, int p2, double g0,
                           double g1, double g2) {
    FJ_V M[9], Y[9];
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

FJS_INLINE void rot_sym_pm(FJ_V c, FJ_V s, const FJ_V *S, FJ_V *out, int p0, int p1, int p2, double g0,
                           double g1, double g2) {
    const FJ_V cc = c * c, ss = s * s, cs = c * s;
    const FJ_V xx = cc * S[0] - 2.0 * cs * S[1] + ss * S[3];
    const FJ_V xy = cs * (S[0] - S[3]) + (cc - ss) * S[1];
    const FJ_V yy = ss * S[0] + 2.0 * cs * S[1] + cc * S[3];
    const FJ_V xz = c * S[2] - s * S[4], yz = s * S[2] + c * S[4];
    const FJ_V Y[9] = {xx, xy, xz, xy, yy, yz, xz, yz, S[5]};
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

static inline FJ_VINLINE v3 jt_fwd(const jt *t, v3 x) {
    if (!t->fast) return mv(&t->E, x);
    v3 r;
#define CALL_(...) r = fwd_pm(t->c, t->s, x, __VA_ARGS__)
    JT_DISPATCH(t, CALL_)
#undef CALL_
    return r;
}

static inline FJ_VINLINE v3 jt_bwd(const jt *t, v3 y) {
    if (!t->fast) return mtv(&t->E, y);
    v3 r;
#define CALL_(...) r = bwd_pm(t->c, t->s, y, __VA_ARGS__)
    JT_DISPATCH(t, CALL_)
#undef CALL_
    return r;
}

/* E^T X E, X general 3x3 row-major */
static inline FJ_VINLINE void jt_rot_gen(const jt *t, const FJ_V *X, FJ_V *out) {
    if (!t->fast) {
        rot_gen(&t->E, X, out);
        return;
    }
#define CALL_(...) rot_gen_pm(t->c, t->s, X, out, __VA_ARGS__)
    JT_DISPATCH(t, CALL_)
#undef CALL_
}

/* E^T S E, S symmetric (6 entries): Rz S Rz^T in closed form, then the shuffle */
static inline FJ_VINLINE void jt_rot_sym(const jt *t, const FJ_V *S, FJ_V *out) {
    if (!t->fast) {
        rot_sym(&t->E, S, out);
        return;
    }
#define CALL_(...) rot_sym_pm(t->c, t->s, S, out, __VA_ARGS__)
    JT_DISPATCH(t, CALL_)
#undef CALL_
}

static inline FJ_VINLINE void fj_serial_aba_z_impl(const fj_arm *as, const FJ_VT(fj_arm) *a, const FJ_V *q,
                                                   const FJ_V *sq, const FJ_V *cq, const FJ_V *qd, const FJ_V *tau,
                                                   const FJ_V *F, FJ_V *qdd) {
    (void)as;
    const int n = FJ_AS->n;
    jt E[N];
    v3 pn[N], pf[N], cw[N], cv[N], Ut[N], Ub[N];
    FJ_V D[N], u[N];
    v3 w = mk(FJ_VC(0.0), FJ_VC(0.0), FJ_VC(0.0)), v = w;
    for (int i = 0; i < n; ++i) {
        FJ_V si, ci;
        sc_of(q, sq, cq, i, &si, &ci);
        jt_init(FJ_AS, a, i, si, ci, &E[i]);
        const v3 p = ld(a->p0[i]);
        const FJ_V qdi = qd[i];
        v3 wi = jt_fwd(&E[i], w);
        wi.z += qdi;
        const v3 vi = jt_fwd(&E[i], add(v, cross(w, p)));
        cw[i] = mk(qdi * wi.y, -qdi * wi.x, FJ_VC(0.0));
        cv[i] = mk(qdi * vi.y, -qdi * vi.x, FJ_VC(0.0));
        const v3 mc = ld(a->mc_[i]);
        const FJ_V m = a->mass[i];
        const FJ_V *Io = a->Io_[i];
        const v3 nL = add(sv(Io, wi), cross(mc, vi));
        const v3 fL = sub(scl(m, vi), cross(mc, wi));
        pn[i] = add(cross(wi, nL), cross(vi, fL));
        pf[i] = cross(wi, fL);
        w = wi, v = vi;
    }
    /* pass 2: body i's articulated inertia = its rigid one (A = Io, B = [mc]x, C = m 1) + the child's contribution
     * ch (zero at the tip), formed here rather than stored in pass 1 and added to in memory (a chain: one child) */
    artz ch;
    for (int k = 0; k < 6; ++k) ch.A[k] = ch.C[k] = FJ_VC(0.0);
    for (int k = 0; k < 9; ++k) ch.B[k] = FJ_VC(0.0);
    for (int i = n - 1; i >= 0; --i) {
        artz Iv;
        {
            const FJ_V *Io = a->Io_[i], *mc = a->mc_[i], m = a->mass[i];
            for (int k = 0; k < 6; ++k) Iv.A[k] = Io[k] + ch.A[k];
            const FJ_V z0 = FJ_VC(0.0);
            const FJ_V Bi[9] = {z0, -mc[2], mc[1], mc[2], z0, -mc[0], -mc[1], mc[0], z0};
            for (int k = 0; k < 9; ++k) Iv.B[k] = Bi[k] + ch.B[k];
            const FJ_V Ci[6] = {m, z0, z0, m, z0, m};
            for (int k = 0; k < 6; ++k) Iv.C[k] = Ci[k] + ch.C[k];
        }
        const artz *I = &Iv;
        const v3 ut = mk(I->A[2], I->A[4], I->A[5]);
        const v3 ub = mk(I->B[6], I->B[7], I->B[8]);
        Ut[i] = ut, Ub[i] = ub;
        D[i] = ut.z;
        u[i] = tau[i] - F[i] - pn[i].z;
        if (i == 0) break;
        const FJ_V iD = 1.0 / D[i];
        const FJ_V U[6] = {ut.x, ut.y, ut.z, ub.x, ub.y, ub.z};
        FJ_V A[6], B[9], C[6];
        for (int r = 0; r < 3; ++r)
            for (int k = r; k < 3; ++k) {
                A[SYM[r][k]] = I->A[SYM[r][k]] - U[r] * U[k] * iD;
                C[SYM[r][k]] = I->C[SYM[r][k]] - U[3 + r] * U[3 + k] * iD;
            }
        for (int r = 0; r < 3; ++r)
            for (int k = 0; k < 3; ++k) B[3 * r + k] = I->B[3 * r + k] - U[r] * U[3 + k] * iD;
        /* pa = pA + Ia c + U u / D  (c_z = 0) */
        const FJ_V uD = u[i] * iD;
        const FJ_V cwx = cw[i].x, cwy = cw[i].y, cvx = cv[i].x, cvy = cv[i].y;
        const v3 pan = mk(pn[i].x + uD * ut.x + A[0] * cwx + A[1] * cwy + B[0] * cvx + B[1] * cvy,
                          pn[i].y + uD * ut.y + A[1] * cwx + A[3] * cwy + B[3] * cvx + B[4] * cvy,
                          pn[i].z + uD * ut.z + A[2] * cwx + A[4] * cwy + B[6] * cvx + B[7] * cvy);
        const v3 paf = mk(pf[i].x + uD * ub.x + B[0] * cwx + B[3] * cwy + C[0] * cvx + C[1] * cvy,
                          pf[i].y + uD * ub.y + B[1] * cwx + B[4] * cwy + C[1] * cvx + C[3] * cvy,
                          pf[i].z + uD * ub.z + B[2] * cwx + B[5] * cwy + C[2] * cvx + C[4] * cvy);
        /* to the parent: rotate, then shift by p (as in aba()) */
        FJ_V Ar[6], Br[9], Cr[6];
        jt_rot_sym(&E[i], A, Ar);
        jt_rot_gen(&E[i], B, Br);
        jt_rot_sym(&E[i], C, Cr);
        const v3 p = ld(a->p0[i]);
        FJ_V Bp[9];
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
        const FJ_V pbr[3][3] = {{pb[0].x, pb[1].x, pb[2].x}, {pb[0].y, pb[1].y, pb[2].y},
                                  {pb[0].z, pb[1].z, pb[2].z}};
        const FJ_V bpr[3][3] = {{bp[0].x, bp[0].y, bp[0].z}, {bp[1].x, bp[1].y, bp[1].z},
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
    v3 al = mk(FJ_VC(0.0), FJ_VC(0.0), FJ_VC(0.0)), acc = scl(FJ_VC(-1.0), ld(a->gravity));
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
