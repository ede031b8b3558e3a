/* Arm kind FJ_ARM_SERIAL, inverse dynamics and the mass matrix: the RNEA (tau = M qdd + C qd + G), the CRBA (M(q),
 * composite inertias carried down the chain) and forward dynamics by CRBA + RNEA bias + Cholesky, the comparison
 * of the ABA (docs/serial.md §3). Conventions in fj_serial_impl.h. */
#include "fj_serial_impl.h"

/* ------------------------------------------------------------------ RNEA: tau = M qdd + C qd + G (gravity if grav) */
void fj_serial_rnea(const fj_arm *a, const double *q, const double *qd, const double *qdd, int grav, double *tau) {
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
void fj_serial_crba(const fj_arm *a, const double *q, double *M, m3 *E) {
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

/* forward dynamics by CRBA + RNEA bias + Cholesky (M = L L^T) */
void fj_serial_crba_forward(const fj_arm *a, const double *q, const double *qd, const double *tau, const double *F,
                         double *qdd) {
    const int n = a->n;
    double M[N * N], b[N];
    m3 E[N];
    fj_serial_crba(a, q, M, E);
    fj_serial_rnea(a, q, qd, NULL, 1, b);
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
