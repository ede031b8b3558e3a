/* The outer loop of fj_task.h: validation, the motion's interpolation and the impedance law (docs/task.md). */
#include "fj_task.h"
#include "fj_base_impl.h"
#include <math.h>
#include <stdio.h>

static fj_status bad(fj_error *err, const char *name, int j, const char *range, double v) {
    char f[48];
    if (j >= 0) snprintf(f, sizeof f, "outer.%s[%d]", name, j);
    else snprintf(f, sizeof f, "outer.%s", name);
    return fj_err_set(err, f, range, v);
}

fj_status fj_outer_check(const fj_outer *o, const fj_arm *a, int n, fj_error *err) {
    if (o->kind == FJ_OUTER_NONE) return FJ_OK;
    if (o->kind != FJ_OUTER_IMPEDANCE) return bad(err, "kind", -1, "0 none or 1 impedance", o->kind);
    if (o->every < 1) return bad(err, "every", -1, ">= 1 sample", (double)o->every);
    if (o->gravity != 0 && o->gravity != 1) return bad(err, "gravity", -1, "0 or 1", o->gravity);
    if (o->feedforward != 0 && o->feedforward != 1) return bad(err, "feedforward", -1, "0 or 1", o->feedforward);
    for (int j = 0; j < n; ++j) {
        if (!(o->K[j] >= 0.0 && isfinite(o->K[j]))) return bad(err, "K", j, "a finite number >= 0 [N m/rad]", o->K[j]);
        if (!(o->D[j] >= 0.0 && isfinite(o->D[j])))
            return bad(err, "D", j, "a finite number >= 0 [N m s/rad]", o->D[j]);
    }
    if (!o->motion || o->n_motion < 1) return bad(err, "motion", -1, "at least 1 row", (double)o->n_motion);
    if (!(o->dt > 0.0 && isfinite(o->dt))) return bad(err, "dt", -1, "a finite number > 0 [s]", o->dt);
    if (!isfinite(o->t0)) return bad(err, "t0", -1, "a finite number [s]", o->t0);
    for (int64_t i = 0; i < 3 * n * o->n_motion; ++i)
        if (!isfinite(o->motion[i])) return bad(err, "motion", -1, "finite values", o->motion[i]);
    /* the arm must provide its inverse dynamics (a serial arm through fj_arm_init) */
    double q[FJ_MAX_JOINTS] = {0}, tau[FJ_MAX_JOINTS];
    const fj_status st = fj_arm_inverse(a, q, NULL, NULL, 1, tau);
    if (st != FJ_OK) {
        fj_err_set(err, st == FJ_EKIND ? "outer (the arm's kind has no inverse dynamics)"
                                       : "outer (the arm has no inverse dynamics: initialise it first)", NULL, st);
        return st;
    }
    return FJ_OK;
}

/* Quintic Hermite interpolation on [t_i, t_i + h] with s = (t - t_i)/h from the values p, velocities v and
 * accelerations a at both ends: p(s) = c0 + c1 s + ... + c5 s^5 with
 *   c0 = p0, c1 = h v0, c2 = h^2 a0 / 2,
 *   c3 = 10 dp - 6 h v0 - 4 h v1 - (3/2) h^2 a0 + (1/2) h^2 a1,
 *   c4 = -15 dp + 8 h v0 + 7 h v1 + (3/2) h^2 a0 - h^2 a1,
 *   c5 = 6 dp - 3 h v0 - 3 h v1 - (1/2) h^2 a0 + (1/2) h^2 a1,   dp = p1 - p0;
 * q_dot = p'(s) / h, q_ddot = p''(s) / h^2. */
void fj_outer_motion(const fj_outer *o, int n, double t, double *q_d, double *qd_d, double *qdd_d) {
    const double u = (t - o->t0) / o->dt;
    const int64_t last = o->n_motion - 1;
    if (!(u > 0.0) || last == 0 || !(u < (double)last)) {
        /* before the first row (and at it), or at and after the last: that row's q_d; at rest outside the table */
        const int64_t i = (!(u > 0.0) || last == 0) ? 0 : last;
        const double *r = o->motion + 3 * n * i;
        const int inside = (u == 0.0) || (u == (double)last);
        for (int j = 0; j < n; ++j) {
            q_d[j] = r[j];
            qd_d[j] = inside ? r[n + j] : 0.0;
            qdd_d[j] = inside ? r[2 * n + j] : 0.0;
        }
        return;
    }
    const int64_t i = (int64_t)floor(u);
    const double s = u - (double)i, h = o->dt;
    const double *r0 = o->motion + 3 * n * i, *r1 = r0 + 3 * n;
    for (int j = 0; j < n; ++j) {
        const double p0 = r0[j], v0 = h * r0[n + j], a0 = h * h * r0[2 * n + j];
        const double p1 = r1[j], v1 = h * r1[n + j], a1 = h * h * r1[2 * n + j];
        const double dp = p1 - p0;
        const double c2 = 0.5 * a0;
        const double c3 = 10.0 * dp - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
        const double c4 = -15.0 * dp + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
        const double c5 = 6.0 * dp - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1;
        q_d[j] = p0 + s * (v0 + s * (c2 + s * (c3 + s * (c4 + s * c5))));
        qd_d[j] = (v0 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) / h;
        qdd_d[j] = (2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))) / (h * h);
    }
}

void fj_outer_update(const fj_outer *o, const fj_arm *a, int n, double t, const double *q, const double *qd,
                     fj_outer_state *s) {
    double q_d[FJ_MAX_JOINTS], qd_d[FJ_MAX_JOINTS], qdd_d[FJ_MAX_JOINTS];
    double g[FJ_MAX_JOINTS] = {0}, ff[FJ_MAX_JOINTS] = {0};
    fj_outer_motion(o, n, t, q_d, qd_d, qdd_d);
    /* g(q): the RNEA at the measured q, at rest */
    if (o->gravity) fj_arm_inverse(a, q, NULL, NULL, 1, g);
    /* M(q_d) q_ddot_d + C(q_d, q_dot_d) q_dot_d: the RNEA along the motion, without gravity */
    if (o->feedforward) fj_arm_inverse(a, q_d, qd_d, qdd_d, 0, ff);
    /* tau_d = g(q) + K (q_d - q) + D (q_dot_d - q_dot) + ff, plus the caller's residual (0: the law's bits) */
    for (int j = 0; j < n; ++j)
        s->tau_d[j] = g[j] + o->K[j] * (q_d[j] - q[j]) + o->D[j] * (qd_d[j] - qd[j]) + ff[j] + s->tau_res[j];
    s->n_updates += 1;
}
