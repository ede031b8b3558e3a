/* Standalone C tests of the core (run by ctest from `make test`): no Python involved. */
#include "fj.h"
#include "fj_paper_model.h"
#include <math.h>
#include <stdio.h>
#include <string.h>
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static int failures = 0;
#define CHECK(cond, ...)                                  \
    do {                                                  \
        if (!(cond)) {                                    \
            ++failures;                                   \
            printf("FAIL %s:%d: ", __FILE__, __LINE__);   \
            printf(__VA_ARGS__);                          \
            printf("\n");                                 \
        }                                                 \
    } while (0)

/* the paper's robot with a 10 N m step on both joints */
static void paper_model(fj_model *m, const char *ctrl) {
    fj_paper_model(m, ctrl);
    for (int j = 0; j < 2; ++j) {
        m->ref[j].kind = FJ_REF_STEP;
        m->ref[j].a = 10.0;
    }
}

/* M(q) of fj_arm_terms is symmetric and positive definite and matches model.md §2 stretched out (q2 = 0);
 * C satisfies the Christoffel identity; G vanishes hanging straight down; an unknown arm kind is refused. */
static void test_arm(void) {
    fj_arm a;
    memset(&a, 0, sizeof a);
    a.kind = FJ_ARM_PLANAR2; a.n = 2; a.M1 = 4; a.M2 = 2; a.L1 = 0.5; a.L2 = 0.5; a.g = 9.81; a.eps_c = 0.01;
    double M[4], Cqd[2], G[2], F[2];
    for (int i = 0; i < 200; ++i) {
        double q[2] = {-3.0 + 0.031 * i, 2.0 - 0.023 * i}, qd[2] = {1.5 - 0.017 * i, -2.0 + 0.029 * i};
        CHECK(fj_arm_terms(&a, q, qd, M, Cqd, G, F) == FJ_OK, "arm terms");
        CHECK(M[1] == M[2], "M not symmetric at %d", i);
        CHECK(M[0] > 0 && M[0] * M[3] - M[1] * M[2] > 0, "M not positive definite at %d", i);
        const double pw = qd[0] * Cqd[0] + qd[1] * Cqd[1];
        /* Christoffel identity qd^T (C qd) = 1/2 qd^T Mdot qd, Mdot = -h sin q2 qd2 [[2, 1], [1, 0]], h = L1 L2 M2
         * (the paper's printed c1 breaks it, and with it the kinetic energy balance) */
        const double h = a.L1 * a.L2 * a.M2;
        const double dM = -h * sin(q[1]) * qd[1];
        const double half_qdMdotqd = 0.5 * dM * (2 * qd[0] * qd[0] + 2 * qd[0] * qd[1]);
        CHECK(fabs(half_qdMdotqd - pw) < 1e-12 * (1 + fabs(pw)), "qd^T(Mdot/2 - C)qd = %g at %d",
              half_qdMdotqd - pw, i);
    }
    double q0[2] = {0.3, 0.0}, z[2] = {0, 0};
    fj_arm_terms(&a, q0, z, M, Cqd, G, F);
    /* stretched out: m22 = L2^2 M2 = 0.5, m12 = m22 + L1 L2 M2 = 1.0, m11 = L1^2 (M1 + M2) + 2 m12 - m22 = 3.0 */
    CHECK(fabs(M[0] - 3.0) < 1e-14 && fabs(M[1] - 1.0) < 1e-14 && fabs(M[3] - 0.5) < 1e-14,
          "M(q2=0) = %g %g %g", M[0], M[1], M[3]);
    CHECK(Cqd[0] == 0.0 && Cqd[1] == 0.0, "C qd at rest");
    /* hanging straight down: no gravity torque */
    double qh[2] = {-M_PI / 2, 0.0};
    fj_arm_terms(&a, qh, z, M, Cqd, G, F);
    CHECK(fabs(G[0]) < 1e-12 && fabs(G[1]) < 1e-12, "G hanging = %g %g", G[0], G[1]);
    /* forward dynamics solves M qdd = tau - C qd - G - F */
    {
        double q[2] = {0.4, -1.1}, qd[2] = {0.7, -0.3}, tau[2] = {3.0, -2.0}, qdd[2];
        CHECK(fj_arm_forward(&a, q, qd, tau, qdd) == FJ_OK, "forward");
        fj_arm_terms(&a, q, qd, M, Cqd, G, F);
        for (int i = 0; i < 2; ++i) {
            const double lhs = M[2 * i] * qdd[0] + M[2 * i + 1] * qdd[1], rhs = tau[i] - Cqd[i] - G[i] - F[i];
            CHECK(fabs(lhs - rhs) < 1e-12 * (1 + fabs(rhs)), "forward row %d: %g vs %g", i, lhs, rhs);
        }
    }
    a.kind = 7;
    CHECK(fj_arm_terms(&a, q0, z, M, Cqd, G, F) == FJ_EKIND, "unknown arm kind accepted");
}

/* model.md §5: the six active vectors have |u_dq| = (4/3) U0 at any theta_e, the zero vectors 0; a common
 * offset changes nothing; the averaged inverter keeps a command inside the hexagon and clips one outside to it. */
static void test_park(void) {
    const double U0 = 120.0;
    for (int i = 0; i < 50; ++i) {
        const double th = -20.0 + 0.83 * i;
        for (int v = 0; v < 8; ++v) {
            const double u1 = (v & 1) ? U0 : -U0, u2 = (v & 2) ? U0 : -U0, u3 = (v & 4) ? U0 : -U0;
            double ud, uq, ud2, uq2;
            fj_park(th, u1, u2, u3, &ud, &uq);
            const double r = hypot(ud, uq);
            if (v == 0 || v == 7)
                CHECK(r < 1e-12, "zero vector %d gives %g V", v, r);
            else
                CHECK(fabs(r - 4.0 / 3.0 * U0) < 1e-12 * U0, "active vector %d: |u| = %.15g V", v, r);
            fj_park(th, u1 + 37.0, u2 + 37.0, u3 + 37.0, &ud2, &uq2);
            CHECK(fabs(ud2 - ud) < 1e-12 * U0 && fabs(uq2 - uq) < 1e-12 * U0, "zero sequence changes u_dq");
        }
        /* a small command is untouched, a large one lands between the in- and circumradius, direction kept */
        double ud = 50.0, uq = -30.0;
        CHECK(fj_avg_inverter(th, U0, &ud, &uq) == 0 && ud == 50.0 && uq == -30.0, "small command clipped");
        ud = 500.0; uq = 300.0;
        CHECK(fj_avg_inverter(th, U0, &ud, &uq) == 1, "large command not clipped");
        const double r = hypot(ud, uq);
        CHECK(r <= 4.0 / 3.0 * U0 * (1 + 1e-12) && r >= 4.0 / 3.0 * U0 * cos(M_PI / 6) * (1 - 1e-12),
              "clipped |u| = %g", r);
        CHECK(fabs(ud * 300.0 - uq * 500.0) < 1e-9 * r * 500.0 && ud > 0, "direction changed");
    }
}

int main(void) {
    static fj_model m;
    static fj_data d;
    /* DSMC tracks a 10 N m step on both joints within 2 % after 0.1 s */
    paper_model(&m, "dsmc");
    CHECK(fj_model_init(&m, &d) == FJ_OK, "init: %s", d.err.field);
    double x0[12] = {-M_PI / 2, 0, 0, 0, -M_PI / 2, 0, 0, 0, 0, 0, 0, 0};
    CHECK(fj_data_reset(&m, &d, x0, 12) == FJ_OK, "reset");
    CHECK(fj_step(&m, &d, 150000) == FJ_OK, "run");
    for (int j = 0; j < 2; ++j) {
        double tau = m.plant.joint[j].k * (d.x[4 + j] - d.x[j]);
        CHECK(fabs(tau - 10.0) < 0.2, "joint %d tau = %g", j, tau);
    }
    /* a negative stiffness is rejected and named */
    paper_model(&m, "dsmc");
    m.plant.joint[1].k = -5.0;
    CHECK(fj_model_init(&m, &d) == FJ_EARG, "negative k accepted");
    CHECK(strcmp(d.err.field, "joint[1].k (must be a finite number > 0)") == 0, "err_field = %s", d.err.field);
    CHECK(d.err.value == -5.0, "err_value = %g", d.err.value);
    /* a bad controller parameter is named with its joint, controller and allowed range */
    paper_model(&m, "dsmc");
    m.drive[1].p.dsmc.c1 = -2.0;
    CHECK(fj_model_init(&m, &d) == FJ_EARG, "negative c1 accepted");
    CHECK(strcmp(d.err.field, "ctrl[1].dsmc.c1 (must be a finite number > 0)") == 0, "err_field = %s", d.err.field);
    CHECK(d.err.value == -2.0, "err_value = %g", d.err.value);
    /* an unknown controller kind is rejected */
    paper_model(&m, "dsmc");
    m.drive[0].kind = 99;
    CHECK(fj_model_init(&m, &d) == FJ_EKIND, "unknown controller accepted");
    CHECK(fj_drive_find("no such drive") == -1 && fj_drive_find("dsmc") >= 0, "fj_drive_find");
    /* every public entry point refuses a model whose init failed */
    CHECK(fj_data_reset(&m, &d, x0, 12) == FJ_EINIT, "reset after a failed init accepted");
    CHECK(fj_step(&m, &d, 10) == FJ_EINIT, "step after a failed init accepted");
    /* the n-joint path gives the planar fast path's result on the paper's robot (open loop: same rounding up to
     * the stage trig, which the fast path shares between stages) */
    {
        static fj_model m2;
        static fj_data d2;
        static const double tab[4] = {0.0, 5.0, 20.0, 0.0};
        for (int path = 0; path < 2; ++path) {
            fj_model *mm = path ? &m2 : &m;
            fj_data *dd = path ? &d2 : &d;
            paper_model(mm, "dsmc");
            for (int j = 0; j < 2; ++j) {
                mm->drive[j].kind = fj_drive_find("open_dq");
                mm->drive[j].p.open.table = tab;
                mm->drive[j].p.open.n_table = 1;
            }
            mm->path = path ? FJ_PATH_GENERIC : FJ_PATH_AUTO;
            CHECK(fj_model_init(mm, dd) == FJ_OK, "init open_dq: %s", dd->err.field);
            CHECK(fj_data_reset(mm, dd, x0, 12) == FJ_OK, "reset open_dq");
            CHECK(fj_step(mm, dd, 20000) == FJ_OK, "step open_dq");
        }
        for (int i = 0; i < 12; ++i)
            CHECK(fabs(d.x[i] - d2.x[i]) <= 1e-9 * (1.0 + fabs(d.x[i])), "generic path x[%d] = %.17g vs %.17g", i,
                  d2.x[i], d.x[i]);
    }
    /* a NaN in the state stops the run with the time */
    paper_model(&m, "dsmc");
    fj_model_init(&m, &d);
    fj_data_reset(&m, &d, x0, 12);
    fj_run(&m, &d, 10);
    d.x[5] = NAN;
    CHECK(fj_run(&m, &d, 10) == FJ_ENONFINITE, "NaN not detected");
    CHECK(fabs(d.fail_t - 10e-6) < 1e-12, "fail_t = %g", d.fail_t);
    test_arm();
    test_park();
    printf("%d failed\n", failures);
    return failures ? 1 : 0;
}
