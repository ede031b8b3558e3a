/* Template (csrc/base/fj_inst_impl.h): the serial arm's 3-vectors, 3x3 matrices, joint rotations and sin/cos helper
 * over the value type FJ_V (conventions in fj_serial_impl.h). Instantiated for double by fj_serial_impl.h and for the
 * batched lanes by csrc/engine/lanes/fj_aba_lanes.c, with the plain names (v3, mk, add, ...): a unit includes it
 * once. The joint rotation takes the arm twice: its structure (as: the axis flags, always a scalar arm) and its
 * numbers (a: the instance's arm type, the lanes' image of it). No include guard. */

typedef struct {
    FJ_V x, y, z;
} v3;

static inline FJ_VINLINE v3 mk(FJ_V x, FJ_V y, FJ_V z) { v3 r = {x, y, z}; return r; }
static inline FJ_VINLINE v3 ld(const FJ_V *p) { return mk(p[0], p[1], p[2]); }
static inline FJ_VINLINE v3 add(v3 a, v3 b) { return mk(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline FJ_VINLINE v3 sub(v3 a, v3 b) { return mk(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline FJ_VINLINE v3 scl(FJ_V s, v3 a) { return mk(s * a.x, s * a.y, s * a.z); }
static inline FJ_VINLINE FJ_V dot(v3 a, v3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline FJ_VINLINE v3 cross(v3 a, v3 b) {
    return mk(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

/* 3x3 row-major matrices */
typedef struct {
    FJ_V m[9];
} m3;

static inline FJ_VINLINE v3 mv(const m3 *A, v3 v) {
    const FJ_V *m = A->m;
    return mk(m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
              m[6] * v.x + m[7] * v.y + m[8] * v.z);
}
static inline FJ_VINLINE v3 mtv(const m3 *A, v3 v) {
    const FJ_V *m = A->m;
    return mk(m[0] * v.x + m[3] * v.y + m[6] * v.z, m[1] * v.x + m[4] * v.y + m[7] * v.z,
              m[2] * v.x + m[5] * v.y + m[8] * v.z);
}
/* symmetric 3x3 stored as (xx, xy, xz, yy, yz, zz) */
static inline FJ_VINLINE v3 sv(const FJ_V *S, v3 v) {
    return mk(S[0] * v.x + S[1] * v.y + S[2] * v.z, S[1] * v.x + S[3] * v.y + S[4] * v.z,
              S[2] * v.x + S[4] * v.y + S[5] * v.z);
}

/* E_i: rotation from the parent's coordinates to body i's, E = (R0 Rot(a, q))^T. */
static inline FJ_VINLINE void joint_E_cs2(const fj_arm *as, const FJ_VT(fj_arm) *a, int i, FJ_V s, FJ_V c, m3 *E) {
    const FJ_V *R = a->R0[i];
    if (as->zaxis_[i]) {
        /* R0 Rz: columns c R0[:,0] + s R0[:,1], -s R0[:,0] + c R0[:,1], R0[:,2]; E's rows are those columns */
        for (int k = 0; k < 3; ++k) {
            const FJ_V r0 = R[3 * k], r1 = R[3 * k + 1];
            E->m[k] = c * r0 + s * r1;
            E->m[3 + k] = c * r1 - s * r0;
            E->m[6 + k] = R[3 * k + 2];
        }
        return;
    }
    /* Rodrigues: Rot = c 1 + s [a]x + (1 - c) a a^T */
    const FJ_V *ax = a->axis[i];
    const FJ_V t = 1.0 - c;
    const FJ_V x = ax[0], y = ax[1], z = ax[2];
    const FJ_V Q[9] = {c + t * x * x, t * x * y - s * z, t * x * z + s * y,
                         t * x * y + s * z, c + t * y * y, t * y * z - s * x,
                         t * x * z - s * y, t * y * z + s * x, c + t * z * z};
    /* E[r][k] = (R0 Q)[k][r] = sum_l R0[k][l] Q[l][r] */
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
            E->m[3 * r + k] = R[3 * k] * Q[r] + R[3 * k + 1] * Q[3 + r] + R[3 * k + 2] * Q[6 + r];
}

static inline FJ_VINLINE void joint_E2(const fj_arm *as, const FJ_VT(fj_arm) *a, int i, FJ_V q, m3 *E) {
    FJ_V s, c;
    FJ_VN(fj_sincos_rr)(q, &s, &c);
    joint_E_cs2(as, a, i, s, c, E);
}

/* sin and cos of q_i: given (sq, cq not NULL) or evaluated */
static inline FJ_VINLINE void sc_of(const FJ_V *q, const FJ_V *sq, const FJ_V *cq, int i, FJ_V *s, FJ_V *c) {
    if (sq) *s = sq[i], *c = cq[i];
    else FJ_VN(fj_sincos_rr)(q[i], s, c);
}

/* R S R^T for symmetric S (6 entries), R = E^T */
static inline FJ_VINLINE void rot_sym(const m3 *E, const FJ_V *S, FJ_V *out) {
    /* columns of R^T ... compute T = S E (3x3), out = E^T T */
    FJ_V T[9];
    for (int r = 0; r < 3; ++r) {
        const v3 col = sv(S, mk(E->m[r], E->m[3 + r], E->m[6 + r])); /* S times column r of E */
        T[r] = col.x, T[3 + r] = col.y, T[6 + r] = col.z;
    }
    /* out = E^T T: out[i][j] = sum_k E[k][i] T[k][j] */
    const FJ_V *e = E->m;
    out[0] = e[0] * T[0] + e[3] * T[3] + e[6] * T[6];
    out[1] = e[0] * T[1] + e[3] * T[4] + e[6] * T[7];
    out[2] = e[0] * T[2] + e[3] * T[5] + e[6] * T[8];
    out[3] = e[1] * T[1] + e[4] * T[4] + e[7] * T[7];
    out[4] = e[1] * T[2] + e[4] * T[5] + e[7] * T[8];
    out[5] = e[2] * T[2] + e[5] * T[5] + e[8] * T[8];
}
