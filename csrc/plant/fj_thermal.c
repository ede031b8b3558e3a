/* A motor's thermal network (fj_thermal.h, docs/thermal.md): validation, the exact discrete-time step derived once,
 * runs over a sequence of losses and the periodic steady state of a repeated one. The step itself is inline in
 * fj_thermal_impl.h, shared with the engine's thermal stage. */
#include "fj_thermal_impl.h"
#include "fj_base_impl.h"
#include <math.h>
#include <stdio.h>
#include <string.h>

/* absolute zero [C]: temperatures must be above it */
#define FJ_ZERO_C (-273.15)

static fj_status bad(fj_error *err, int j, const char *name, const char *range, double v) {
    char f[64];
    snprintf(f, sizeof f, "joint[%d].thermal.%s", j, name);
    return fj_err_set(err, f, range, v);
}

fj_status fj_thermal_check(const fj_thermal *p, int j, fj_error *err) {
    if (p->kind == FJ_THERMAL_NONE) return FJ_OK;
    if (p->kind != FJ_THERMAL_ONE && p->kind != FJ_THERMAL_TWO) {
        bad(err, j, "kind", "0 none, 1 one node, 2 two nodes", p->kind);
        return FJ_EKIND;
    }
    static const char *const pos = "a finite number > 0", *const temp = "a finite temperature > -273.15 C";
#define POS_(f) if (!(p->f > 0.0 && isfinite(p->f))) return bad(err, j, #f, pos, p->f)
#define TEMP_(f) if (!(p->f > FJ_ZERO_C && isfinite(p->f))) return bad(err, j, #f, temp, p->f)
    POS_(R_th1);
    POS_(tau_w);
    if (p->kind == FJ_THERMAL_TWO) {
        POS_(R_th2);
        POS_(tau_m);
    }
    TEMP_(T_ambient);
    TEMP_(T_ref);
    TEMP_(T_w0);
    if (p->kind == FJ_THERMAL_TWO) TEMP_(T_h0);
#undef POS_
#undef TEMP_
    if (!(p->T_max > p->T_ambient && isfinite(p->T_max))) return bad(err, j, "T_max", "a finite number > T_ambient", p->T_max);
    if (!(p->alpha_R >= 0.0 && p->alpha_R <= 0.01)) return bad(err, j, "alpha_R", "0 .. 0.01 [1/K]", p->alpha_R);
    if (!(p->alpha_k >= -0.01 && p->alpha_k <= 0.0)) return bad(err, j, "alpha_k", "-0.01 .. 0 [1/K]", p->alpha_k);
    /* a positive resistance at every start temperature and at the ambient (the network never goes below the lowest
     * of them). The torque constant is not checked: with alpha_k < 0 it reaches 0 at T_ref + 1 / |alpha_k|, at
     * least 100 K above T_ref */
    double lo = p->T_ambient < p->T_w0 ? p->T_ambient : p->T_w0;
    if (p->kind == FJ_THERMAL_TWO && p->T_h0 < lo) lo = p->T_h0;
    if (!(1.0 + p->alpha_R * (lo - p->T_ref) > 0.0))
        return bad(err, j, "alpha_R", "R(T) > 0 at T_ambient, T_w0, T_h0", p->alpha_R);
    return FJ_OK;
}

void fj_thermal_init(const fj_thermal *p, double h, fj_thermal_coeffs *c) {
    memset(c, 0, sizeof *c);
    c->kind = p->kind;
    c->h = h;
    if (p->kind == FJ_THERMAL_ONE) {
        /* dx/dt = -x / tau_w + (R_th1 / tau_w) P:  D = e^{-h/tau_w} - 1,  G = -R_th1 (e^{-h/tau_w} - 1) */
        const double e = expm1(-h / p->tau_w);
        c->D[0] = e;
        c->G[0] = -p->R_th1 * e;
        c->lambda[0] = -1.0 / p->tau_w;
        return;
    }
    if (p->kind != FJ_THERMAL_TWO) return;
    /* A = [[-1/tau_w, 1/tau_w], [R_th2 / (R_th1 tau_m), -(R_th1 + R_th2) / (R_th1 tau_m)]],  b = (R_th1 / tau_w, 0):
     * real distinct eigenvalues l1 < l2 < 0 (docs/thermal.md §2), projectors P1 = (A - l2 I) / (l1 - l2),
     * P2 = (A - l1 I) / (l2 - l1), so that D = e^{A h} - I = sum_i expm1(l_i h) P_i and
     * G = A^-1 D b = sum_i (expm1(l_i h) / l_i) P_i b, with no cancellation at small h */
    const double R1 = p->R_th1, R2 = p->R_th2;
    const double A[4] = {-1.0 / p->tau_w, 1.0 / p->tau_w, R2 / (R1 * p->tau_m), -(R1 + R2) / (R1 * p->tau_m)};
    const double tr = A[0] + A[3];
    const double det = 1.0 / (p->tau_w * p->tau_m); /* A[0] A[3] - A[1] A[2] */
    const double disc = tr * tr - 4.0 * det;
    const double l1 = 0.5 * (tr - sqrt(disc)); /* the more negative one, without cancellation (tr < 0) */
    const double l2 = det / l1;
    const double b0 = R1 / p->tau_w;
    const double e1 = expm1(l1 * h), e2 = expm1(l2 * h);
    const double w = 1.0 / (l1 - l2);
    /* P1 = w (A - l2 I), P2 = -w (A - l1 I) */
    const double P1[4] = {w * (A[0] - l2), w * A[1], w * A[2], w * (A[3] - l2)};
    const double P2[4] = {-w * (A[0] - l1), -w * A[1], -w * A[2], -w * (A[3] - l1)};
    for (int i = 0; i < 4; ++i) c->D[i] = e1 * P1[i] + e2 * P2[i];
    c->G[0] = (e1 / l1) * P1[0] * b0 + (e2 / l2) * P2[0] * b0;
    c->G[1] = (e1 / l1) * P1[2] * b0 + (e2 / l2) * P2[2] * b0;
    c->lambda[0] = l1;
    c->lambda[1] = l2;
}

void fj_thermal_reset(const fj_thermal *p, double R, fj_thermal_state *s) {
    memset(s, 0, sizeof *s);
    s->x_w = p->T_w0 - p->T_ambient;
    s->x_h = p->kind == FJ_THERMAL_TWO ? p->T_h0 - p->T_ambient : 0.0;
    s->T_w = p->T_ambient + s->x_w;
    s->T_h = p->T_ambient + s->x_h;
    s->T_w_peak = s->T_w;
    if (s->T_w >= p->T_max) s->over = 1; /* t_over = 0 */
    s->R = fj_thermal_R(p, R, s->T_w);
    s->kappa = fj_thermal_kappa(p, s->T_w, s->T_h);
}

void fj_thermal_run(const fj_thermal *p, const fj_thermal_coeffs *c, double R, int64_t n, const double *i2,
                    int64_t stride, int derate, double t0, fj_thermal_state *s, double *T_w, double *T_h) {
    for (int64_t k = 0; k < n; ++k) {
        if (T_w) T_w[k * stride] = s->T_w;
        if (T_h) T_h[k * stride] = s->T_h;
        double q = i2[k * stride];
        if (derate) q /= s->kappa * s->kappa;
        fj_thermal_step(p, c, R, s, q, t0 + (double)k * c->h);
    }
}

/* One period's affine map from its start x0 (rises): x_n = x0 + E x0 + f, E and f accumulated step by step as
 *   x_{k+1} = (I + F_k) x_k + G a_k,  F_k = D + G b_k e_1^T,  P_k = a_k + b_k x_w,k
 * with P_k = (3/2) R (1 + alpha_R (T_a + x_w,k - T_ref)) i2_k / kappa_k^2 (fj_thermal_step's loss written as affine
 * in x_w,k), E kept apart from I so that nothing small is lost against 1. With derating, kappa_k is taken along the
 * trajectory from x0 (run alongside by fj_thermal_step), which makes the map exact for that trajectory's currents. */
static void period_map(const fj_thermal *p, const fj_thermal_coeffs *c, double R, int64_t n, const double *i2,
                       int64_t stride, int derate, const double x0[2], double E[4], double f[2]) {
    double e[4] = {0.0, 0.0, 0.0, 0.0}, g[2] = {0.0, 0.0};
    const double r0 = 1.5 * R * (1.0 + p->alpha_R * (p->T_ambient - p->T_ref)), r1 = 1.5 * R * p->alpha_R;
    fj_thermal_state s;
    memset(&s, 0, sizeof s);
    s.x_w = x0[0];
    s.x_h = x0[1];
    s.T_w = p->T_ambient + x0[0];
    s.T_h = p->T_ambient + x0[1];
    s.R = fj_thermal_R(p, R, s.T_w);
    s.kappa = fj_thermal_kappa(p, s.T_w, s.T_h);
    for (int64_t k = 0; k < n; ++k) {
        const double q = derate ? i2[k * stride] / (s.kappa * s.kappa) : i2[k * stride];
        const double a = r0 * q, b = r1 * q;
        const double F[4] = {c->D[0] + c->G[0] * b, c->D[1], c->D[2] + c->G[1] * b, c->D[3]};
        /* (I + F)(I + e) = I + (F + e + F e);  (I + F) g + G a */
        const double ne[4] = {F[0] + e[0] + (F[0] * e[0] + F[1] * e[2]), F[1] + e[1] + (F[0] * e[1] + F[1] * e[3]),
                              F[2] + e[2] + (F[2] * e[0] + F[3] * e[2]), F[3] + e[3] + (F[2] * e[1] + F[3] * e[3])};
        const double ng[2] = {g[0] + (F[0] * g[0] + F[1] * g[1]) + c->G[0] * a,
                              g[1] + (F[2] * g[0] + F[3] * g[1]) + c->G[1] * a};
        memcpy(e, ne, sizeof e);
        memcpy(g, ng, sizeof g);
        if (derate) fj_thermal_step(p, c, R, &s, q, 0.0);
    }
    memcpy(E, e, sizeof e);
    memcpy(f, g, sizeof g);
}

/* the loss grows with the winding temperature faster than the network sheds it (err.field has 96 characters) */
static const char *const RUNAWAY = "thermal (no periodic steady state: thermal runaway)";

fj_status fj_thermal_periodic(const fj_thermal *p, const fj_thermal_coeffs *c, double R, int64_t n, const double *i2,
                              int64_t stride, int derate, double *T_w0, double *T_h0, fj_error *err) {
    if (p->kind == FJ_THERMAL_NONE || n < 1) return fj_err_set(err, "thermal (none, or an empty period)", NULL, n);
    const int two = p->kind == FJ_THERMAL_TWO;
    derate = derate && p->alpha_k != 0.0; /* without derating one map is exact: no iteration */
    double x[2] = {0.0, 0.0};
    for (int it = 0; it < 100; ++it) {
        double E[4], f[2], nx[2];
        period_map(p, c, R, n, i2, stride, derate, x, E, f);
        /* the period map x -> (I + E) x + f has a stable fixed point iff the eigenvalues of I + E lie inside the
         * unit circle; the point solves -E x = f */
        if (!two) {
            const double m = 1.0 + E[0];
            if (!(fabs(m) < 1.0) || !(E[0] != 0.0)) return fj_err_set(err, RUNAWAY, NULL, m);
            nx[0] = -f[0] / E[0];
            nx[1] = 0.0;
        } else {
            const double m0 = 1.0 + E[0], m3 = 1.0 + E[3];
            const double tr = m0 + m3, dm = m0 * m3 - E[1] * E[2];
            const double disc = tr * tr - 4.0 * dm;
            const double rho = disc >= 0.0 ? fmax(fabs(0.5 * (tr + sqrt(disc))), fabs(0.5 * (tr - sqrt(disc))))
                                           : sqrt(dm);
            const double det = E[0] * E[3] - E[1] * E[2];
            if (!(rho < 1.0) || !(det != 0.0)) return fj_err_set(err, RUNAWAY, NULL, rho);
            nx[0] = -(E[3] * f[0] - E[1] * f[1]) / det;
            nx[1] = -(-E[2] * f[0] + E[0] * f[1]) / det;
        }
        if (!(isfinite(nx[0]) && isfinite(nx[1])))
            return fj_err_set(err, "thermal (no periodic steady state: not finite)", NULL, nx[0]);
        const double moved = fmax(fabs(nx[0] - x[0]), fabs(nx[1] - x[1]));
        x[0] = nx[0];
        x[1] = nx[1];
        if (!derate || moved < 1e-9) {
            *T_w0 = p->T_ambient + x[0];
            *T_h0 = p->T_ambient + x[1];
            return FJ_OK;
        }
    }
    return fj_err_set(err, "thermal (no periodic steady state: 100 iterations)", NULL, 100);
}
