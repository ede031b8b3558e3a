/* Arm kind FJ_ARM_SERIAL, forward dynamics by the articulated-body algorithm in three O(n) passes: the general form
 * (any axes) and the form for arms whose every axis is +z (what flexjoint.Arm.from_urdf gives, docs/serial.md §1).
 * Conventions in fj_serial_impl.h; the +z form is the template fj_serial_aba_z_tpl_impl.h, shared with the batched
 * lanes. */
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

#define FJ_AS a
#include "fj_serial_aba_z_tpl_impl.h"
#undef FJ_AS

void fj_serial_aba_z(const fj_arm *a, const double *q, const double *sq, const double *cq, const double *qd,
                     const double *tau, const double *F, double *qdd) {
    fj_serial_aba_z_impl(a, a, q, sq, cq, qd, tau, F, qdd);
}
