/* Standalone C tests of the core (run by ctest from `make test`): no Python involved. */
#include "fj.h"
#include "fj_paper_model.h"
#include "fj_drive_open.h"
#include "fj_thermal_impl.h"
#include <math.h>
#include <stdint.h>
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

static void test_protection(const double *x0);
static void test_finite_inputs(const double *x0);
static void test_task(const double *x0);
static void test_thermal(const double *x0);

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

/* The public entry points protect themselves (issue 13): NULL arguments, an uninitialised model, fields that size
 * the loops changed after fj_model_init, n_sub out of 1 .. 1000; and the sane ranges of references and sensing. */
static void test_protection(const double *x0) {
    static fj_model m;
    static fj_data d;
    CHECK(fj_model_init(NULL, &d) == FJ_EARG && fj_model_init(&m, NULL) == FJ_EARG, "NULL accepted by init");
    CHECK(fj_data_reset(NULL, &d, x0, 12) == FJ_EARG && fj_step(&m, NULL, 1) == FJ_EARG, "NULL accepted");
    memset(&m, 0, sizeof m);
    memset(&d, 0, sizeof d);
    CHECK(fj_data_reset(&m, &d, x0, 12) == FJ_EINIT, "reset of a never initialised model accepted");
    CHECK(fj_step(&m, &d, 1) == FJ_EINIT, "step of an uninitialised model");
    /* n changed after init: fj_data_reset would write 6 n = 66 states into x[64] */
    static double big[66];
    paper_model(&m, "dsmc");
    CHECK(fj_model_init(&m, &d) == FJ_OK, "init");
    m.n = 11;
    CHECK(fj_data_reset(&m, &d, big, 66) == FJ_EARG, "reset with n = 11 accepted");
    CHECK(strstr(d.err.field, "n (changed") == d.err.field && d.err.value == 11.0, "err = %s", d.err.field);
    CHECK(fj_step(&m, &d, 1) == FJ_EINIT, "step after a refused reset accepted");
    m.n = 2;
    CHECK(fj_data_reset(&m, &d, x0, 12) == FJ_OK, "reset");
    m.nx = 64;
    CHECK(fj_step(&m, &d, 1) == FJ_EARG, "step with nx changed accepted");
    m.nx = 16;
    /* n_sub: bounded at init and at every step */
    for (int v = 0; v < 3; ++v) {
        const int bad_sub[3] = {0, -3, 1001};
        paper_model(&m, "dsmc");
        CHECK(fj_model_init(&m, &d) == FJ_OK && fj_data_reset(&m, &d, x0, 12) == FJ_OK, "init");
        m.n_sub = bad_sub[v];
        CHECK(fj_step(&m, &d, 1) == FJ_EARG && strstr(d.err.field, "n_sub") == d.err.field, "step n_sub %d", bad_sub[v]);
        CHECK(fj_model_init(&m, &d) == FJ_EARG && strcmp(d.err.field, "n_sub (must be 1 .. 1000)") == 0,
              "init n_sub %d: %s", bad_sub[v], d.err.field);
    }
    paper_model(&m, "dsmc");
    m.n_sub = 1000;
    CHECK(fj_model_init(&m, &d) == FJ_OK && fj_data_reset(&m, &d, x0, 12) == FJ_OK && fj_step(&m, &d, 2) == FJ_OK,
          "n_sub = 1000 refused");
    m.drive[1].kind = 77;
    CHECK(fj_step(&m, &d, 1) == FJ_EARG, "step with a drive kind changed after init accepted");
    /* every kind and reference table fj_model_init saw is checked again: a changed one is refused by name (before
     * the rebuild of the engine, a changed kind crashed fj_step) */
    {
        const int dsmc = fj_drive_find("dsmc"), foc = fj_drive_find("foc");
        static const double one_row[4] = {0.0, 1.0, 0.0, 0.0};
        for (int c = 0; c < 6; ++c) {
            paper_model(&m, "dsmc");
            CHECK(fj_model_init(&m, &d) == FJ_OK && fj_data_reset(&m, &d, x0, 12) == FJ_OK, "init %d", c);
            const char *expect = NULL;
            switch (c) {
            case 0: m.drive[0].kind = foc, expect = "ctrl[0].kind"; break;
            case 1: m.plant.arm.kind = FJ_ARM_SERIAL, expect = "arm.kind"; break;
            case 2: m.plant.inverter[1].kind = FJ_INV_PWM, expect = "inverter[1].kind"; break;
            case 3: m.ref[0].kind = FJ_REF_TABLE, m.ref[0].table = one_row, m.ref[0].n_table = 1, expect = "ref[0]"; break;
            case 4: m.sensing[1].kind = FJ_SENSE_MODEL, m.sensing[1].torque = 9, expect = "sensing[1].torque"; break;
            default: m.ref[1].kind = FJ_REF_EXTERNAL; break; /* allowed: the value set between calls */
            }
            const fj_status st = fj_step(&m, &d, 5);
            if (expect)
                CHECK(st != FJ_OK && strncmp(d.err.field, expect, strlen(expect)) == 0, "changed %d: %d %s", c, st,
                      d.err.field);
            else
                CHECK(st == FJ_OK, "FJ_REF_EXTERNAL between calls refused: %s", d.err.field);
        }
        (void)dsmc;
    }
    /* sizes that would overflow the row arithmetic, and the data's bookkeeping set by the caller */
    {
        static const double row[4] = {0.0, 1.0, 0.0, 0.0};
        paper_model(&m, "dsmc");
        m.ref[0].kind = FJ_REF_TABLE, m.ref[0].table = row, m.ref[0].n_table = INT64_MAX / 3, m.ref[0].dt = 1e-3;
        CHECK(fj_model_init(&m, &d) == FJ_EARG && strstr(d.err.field, "ref[0].n_table") == d.err.field,
              "a huge table size: %s", d.err.field);
        paper_model(&m, "dsmc");
        CHECK(fj_model_init(&m, &d) == FJ_OK && fj_data_reset(&m, &d, x0, 12) == FJ_OK, "init");
        d.rec_count = -1;
        CHECK(fj_step(&m, &d, 1) == FJ_EARG && strstr(d.err.field, "rec_count") == d.err.field, "rec_count -1: %s",
              d.err.field);
        d.rec_count = 0;
        d.k = INT64_MAX - 2;
        CHECK(fj_step(&m, &d, 5) == FJ_EARG && strstr(d.err.field, "n_samples") == d.err.field,
              "the sample count overflowing: %s", d.err.field);
    }
    /* references: the sane magnitude bound FJ_REF_MAX */
    const struct { int kind; double a, b, c, dd; const char *field; } refs[] = {
        {FJ_REF_SINE, 1e300, 4.0, 0.0, 0.0, "ref[0].a (must be -1e6 .. 1e6 N m)"},
        {FJ_REF_SINE, 10.0, 1e300, 0.0, 0.0, "ref[0].b (must be 0 .. 1e6 Hz)"},
        {FJ_REF_SINE, 10.0, -1.0, 0.0, 0.0, "ref[0].b (must be 0 .. 1e6 Hz)"},
        {FJ_REF_SINE, 10.0, 4.0, 1e300, 0.0, "ref[0].c (must be -1e6 .. 1e6 rad)"},
        {FJ_REF_SINE, 10.0, 4.0, 0.0, -1e300, "ref[0].d (must be -1e6 .. 1e6 N m)"},
        {FJ_REF_STEP, -1e7, 0.0, 0.0, 0.0, "ref[0].a (must be -1e6 .. 1e6 N m)"},
    };
    for (int i = 0; i < (int)(sizeof refs / sizeof refs[0]); ++i) {
        paper_model(&m, "dsmc");
        m.ref[0].kind = refs[i].kind;
        m.ref[0].a = refs[i].a, m.ref[0].b = refs[i].b, m.ref[0].c = refs[i].c, m.ref[0].d = refs[i].dd;
        CHECK(fj_model_init(&m, &d) == FJ_EARG && strcmp(d.err.field, refs[i].field) == 0, "ref %d: %s", i,
              d.err.field);
    }
    paper_model(&m, "dsmc");
    m.ref[0].kind = FJ_REF_SINE, m.ref[0].a = 1e6, m.ref[0].b = 1e6, m.ref[0].c = -1e6, m.ref[0].d = -1e6;
    CHECK(fj_model_init(&m, &d) == FJ_OK, "bounds themselves refused: %s", d.err.field);
    static const double tab[8] = {1.0, 0, 0, 0, 2e6, 0, 0, 0};
    paper_model(&m, "dsmc");
    m.ref[1].kind = FJ_REF_TABLE, m.ref[1].table = tab, m.ref[1].n_table = 2, m.ref[1].dt = 1e-3;
    CHECK(fj_model_init(&m, &d) == FJ_EARG && strstr(d.err.field, "ref[1].table") == d.err.field, "table 2e6: %s",
          d.err.field);
    /* sensing: a quantization step or gain that under- or overflows */
    const struct { int which; double v; const char *field; } sens[] = {
        {0, 1e-300, "sensing[0].i_range (must be 1e-6 .. 1e6 A)"},
        {0, 1e300, "sensing[0].i_range (must be 1e-6 .. 1e6 A)"},
        {1, 1e-320, "sensing[0].tau_res (must be 0 or 1e-12 .. 1e6 N m)"},
        {2, 1e-300, "sensing[0].diff.L (must be 1e-6 .. 1e30)"},
        {2, 1e300, "sensing[0].diff.L (must be 1e-6 .. 1e30)"},
    };
    for (int i = 0; i < (int)(sizeof sens / sizeof sens[0]); ++i) {
        paper_model(&m, "dsmc");
        fj_sensing *sp = &m.sensing[0];
        sp->kind = FJ_SENSE_MODEL;
        sp->i_range = 60.0, sp->i_bits = 12, sp->diff.order = 2, sp->diff.L = 1e9;
        if (sens[i].which == 0) sp->current = FJ_CURRENT_PHASE, sp->i_range = sens[i].v;
        if (sens[i].which == 1) sp->torque = FJ_TORQUE_SENSOR, sp->tau_res = sens[i].v;
        if (sens[i].which == 2) sp->deriv = FJ_DERIV_LEVANT, sp->diff.L = sens[i].v;
        CHECK(fj_model_init(&m, &d) == FJ_EARG && strcmp(d.err.field, sens[i].field) == 0, "sensing %d: %s", i,
              d.err.field);
    }
}

/* A reference, measurement or drive output that is not finite stops the run at that sample with its time, the
 * (finite) state there and what failed; the state check alone would have run on. */
static void test_finite_inputs(const double *x0) {
    static fj_model m;
    static fj_data d;
    /* an external reference set to NaN between calls: the state stays finite for a while, the run must stop at
     * the first sample that sees it */
    paper_model(&m, "dsmc");
    CHECK(fj_model_init(&m, &d) == FJ_OK, "init");
    CHECK(fj_data_reset(&m, &d, x0, 12) == FJ_OK, "reset");
    CHECK(fj_step(&m, &d, 7) == FJ_OK, "step");
    double x7[16];
    memcpy(x7, d.x, sizeof x7);
    m.ref[1].kind = FJ_REF_EXTERNAL;
    d.ref_ext[1].tau_d = 5.0;
    d.ref_ext[1].tau_d_ddot = INFINITY;
    CHECK(fj_step(&m, &d, 5) == FJ_ENONFINITE, "an infinite reference ran on");
    CHECK(d.fail_src == FJ_FAIL_REF && d.fail_k == 7 && fabs(d.fail_t - 7e-6) < 1e-18, "src %d k %lld t %g",
          d.fail_src, (long long)d.fail_k, d.fail_t);
    CHECK(memcmp(d.fail_x, x7, sizeof x7) == 0 && memcmp(d.x, x7, sizeof x7) == 0, "state at the failing sample");
    /* an infinite torque reading of a finite state (k (theta - q) overflows); a sensor parameter set to NaN after
     * init is refused before the run (fj_model_sane checks the sensing again) */
    paper_model(&m, "dsmc");
    m.sensing[0].kind = FJ_SENSE_MODEL;
    m.sensing[0].torque = FJ_TORQUE_SENSOR;
    CHECK(fj_model_init(&m, &d) == FJ_OK, "init sensor: %s", d.err.field);
    CHECK(fj_data_reset(&m, &d, x0, 12) == FJ_OK, "reset");
    CHECK(fj_step(&m, &d, 3) == FJ_OK, "step");
    m.sensing[0].tau_bias = NAN;
    CHECK(fj_step(&m, &d, 5) == FJ_EARG && strstr(d.err.field, "sensing[0].tau_bias") == d.err.field,
          "a NaN sensor parameter set after init: %s", d.err.field);
    m.sensing[0].tau_bias = 0.0;
    d.x[4] = 1e306;
    CHECK(fj_step(&m, &d, 5) == FJ_ENONFINITE, "an infinite measurement ran on");
    CHECK(d.fail_src == FJ_FAIL_MEAS && d.fail_k == 3, "src %d k %lld", d.fail_src, (long long)d.fail_k);
    for (int i = 0; i < 16; ++i) CHECK(isfinite(d.fail_x[i]), "fail_x[%d] not finite", i);
    /* a state NaN is still a state failure, one sample later */
    paper_model(&m, "dsmc");
    fj_model_init(&m, &d);
    fj_data_reset(&m, &d, x0, 12);
    fj_step(&m, &d, 2);
    d.x[5] = NAN;
    CHECK(fj_step(&m, &d, 3) == FJ_ENONFINITE && d.fail_src == FJ_FAIL_STATE, "state NaN: src %d", d.fail_src);
}

/* The motors' thermal network (docs/thermal.md): the one-node step against its closed form, the two-node steady
 * state, and a network with alpha_R = 0 leaving the paper's DSMC run bit for bit while its winding warms. */
static void test_thermal(const double *x0) {
    fj_thermal p;
    memset(&p, 0, sizeof p);
    p.kind = FJ_THERMAL_ONE;
    p.R_th1 = 2.0, p.tau_w = 10.0, p.T_max = 1000.0, p.T_ambient = 25.0, p.T_ref = 25.0, p.T_w0 = 25.0;
    fj_error err;
    CHECK(fj_thermal_check(&p, 0, &err) == FJ_OK, "thermal check: %s", err.field);
    fj_thermal_coeffs c;
    fj_thermal_init(&p, 1e-3, &c);
    fj_thermal_state s;
    fj_thermal_reset(&p, 1.0, &s);
    /* P = (3/2) R i^2 = 6 W: T_w - T_a = R_th1 P (1 - e^(-t / tau_w)) */
    for (int k = 0; k < 20000; ++k) fj_thermal_step(&p, &c, 1.0, &s, 4.0, 1e-3 * k);
    const double want = 2.0 * 6.0 * (1.0 - exp(-20.0 / 10.0));
    CHECK(fabs((s.T_w - 25.0) - want) < 1e-12 * want, "one node: rise %.17g vs %.17g", s.T_w - 25.0, want);
    CHECK(fabs(s.E - 6.0 * 20.0) < 1e-9, "loss energy %g", s.E);
    p.kind = FJ_THERMAL_TWO;
    p.R_th2 = 3.0, p.tau_m = 50.0, p.T_h0 = 25.0;
    fj_thermal_init(&p, 1.0, &c);
    fj_thermal_reset(&p, 1.0, &s);
    for (int k = 0; k < 5000; ++k) fj_thermal_step(&p, &c, 1.0, &s, 4.0, k);
    CHECK(fabs((s.T_w - 25.0) - 5.0 * 6.0) < 1e-9 && fabs((s.T_h - 25.0) - 3.0 * 6.0) < 1e-9,
          "two nodes: steady rises %g %g (want 30, 18)", s.T_w - 25.0, s.T_h - 25.0);
    p.tau_m = -1.0;
    CHECK(fj_thermal_check(&p, 1, &err) == FJ_EARG && strcmp(err.field, "joint[1].thermal.tau_m (must be a finite "
                                                                         "number > 0)") == 0, "err %s", err.field);
    /* in the plant */
    static fj_model m0, m1;
    static fj_data d0, d1;
    paper_model(&m0, "dsmc");
    paper_model(&m1, "dsmc");
    for (int j = 0; j < 2; ++j) {
        fj_thermal *t = &m1.plant.thermal[j];
        memset(t, 0, sizeof *t);
        t->kind = FJ_THERMAL_TWO;
        t->R_th1 = 0.5, t->R_th2 = 0.5, t->tau_w = 0.01, t->tau_m = 0.1, t->T_max = 200.0, t->T_ambient = 25.0;
        t->T_ref = 25.0, t->T_w0 = 25.0, t->T_h0 = 25.0; /* alpha_R = alpha_k = 0 */
    }
    CHECK(fj_model_init(&m0, &d0) == FJ_OK && fj_model_init(&m1, &d1) == FJ_OK, "init: %s", d1.err.field);
    CHECK(fj_data_reset(&m0, &d0, x0, 12) == FJ_OK && fj_data_reset(&m1, &d1, x0, 12) == FJ_OK, "reset");
    CHECK(fj_step(&m0, &d0, 5000) == FJ_OK && fj_step(&m1, &d1, 2000) == FJ_OK && fj_step(&m1, &d1, 3000) == FJ_OK,
          "run");
    CHECK(memcmp(d0.x, d1.x, sizeof(double) * 16) == 0, "a network with alpha_R = 0 changed the run");
    CHECK(d1.th[0].T_w > 25.0 && d1.th[0].T_w_peak >= d1.th[0].T_w && d1.th[0].E > 0.0, "T_w %g", d1.th[0].T_w);
    CHECK(d0.th[0].T_w == 0.0 && m0.plant.c.thermal_any == 0, "a model without a network has a thermal state");
    /* the kind changed after init is refused */
    m1.plant.thermal[1].kind = FJ_THERMAL_ONE;
    CHECK(fj_step(&m1, &d1, 1) == FJ_EARG && strstr(d1.err.field, "joint[1].thermal.kind") == d1.err.field,
          "changed thermal kind: %s", d1.err.field);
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
    test_thermal(x0);
    /* a negative stiffness is rejected and named */
    paper_model(&m, "dsmc");
    m.plant.joint[1].k = -5.0;
    CHECK(fj_model_init(&m, &d) == FJ_EARG, "negative k accepted");
    CHECK(strcmp(d.err.field, "joint[1].k (must be a finite number > 0)") == 0, "err_field = %s", d.err.field);
    CHECK(d.err.value == -5.0, "err_value = %g", d.err.value);
    /* a bad controller parameter is named with its joint, controller and allowed range */
    paper_model(&m, "dsmc");
    ((fjc_dsmc_params *)&m.drive[1].p)->c1 = -2.0;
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
                fj_open_params *op = (fj_open_params *)&mm->drive[j].p;
                op->table = tab;
                op->n_table = 1;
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
    fj_step(&m, &d, 10);
    d.x[5] = NAN;
    CHECK(fj_step(&m, &d, 10) == FJ_ENONFINITE, "NaN not detected");
    CHECK(fabs(d.fail_t - 10e-6) < 1e-12, "fail_t = %g", d.fail_t);
    test_arm();
    test_park();
    test_protection(x0);
    test_finite_inputs(x0);
    test_task(x0);
    printf("%d failed\n", failures);
    return failures ? 1 : 0;
}

/* max_k |i_k| of joint j in state x (n = 2): i_k = i_d cos theta_k - i_q sin theta_k */
static double phase_peak(const fj_model *m, const double *x, int j) {
    const fj_joint *jp = &m->plant.joint[j];
    const double th = jp->P * jp->gamma * x[4 + j] + jp->theta_e0, id = x[8 + j], iq = x[10 + j];
    double mx = 0.0;
    for (int k = 0; k < 3; ++k) {
        const double a = th - k * 2.0 * M_PI / 3.0;
        const double i = fabs(id * cos(a) - iq * sin(a));
        mx = i > mx ? i : mx;
    }
    return mx;
}

/* docs/task.md: the arm's inverse dynamics against its terms; the outer loop holding the planar arm at a pose with
 * ideal drives; an inverter's trip at exactly the first sample whose phase current passes its rating. */
static void test_task(const double *x0) {
    static fj_model m;
    static fj_data d;
    /* tau = M qdd + C qd + G, and without G */
    paper_model(&m, "dsmc");
    CHECK(fj_model_init(&m, &d) == FJ_OK, "init");
    {
        const double q[2] = {0.4, -1.1}, qd[2] = {0.7, -0.3}, qdd[2] = {2.0, -5.0};
        double M[4], Cqd[2], G[2], F[2], tau[2], tau0[2];
        fj_arm_terms(&m.plant.arm, q, qd, M, Cqd, G, F);
        CHECK(fj_arm_inverse(&m.plant.arm, q, qd, qdd, 1, tau) == FJ_OK, "inverse");
        CHECK(fj_arm_inverse(&m.plant.arm, q, qd, qdd, 0, tau0) == FJ_OK, "inverse without gravity");
        for (int i = 0; i < 2; ++i) {
            const double want = M[2 * i] * qdd[0] + M[2 * i + 1] * qdd[1] + Cqd[i];
            CHECK(fabs(tau0[i] - want) < 1e-12 && fabs(tau[i] - want - G[i]) < 1e-12, "inverse row %d", i);
        }
    }
    /* the outer loop holds the arm at q = (0.3, 0.5) with gravity compensation and ideal drives: tau_d = g(q) */
    {
        static double row[6] = {0.3, 0.5, 0.0, 0.0, 0.0, 0.0};
        paper_model(&m, "dsmc");
        for (int j = 0; j < 2; ++j) {
            m.drive[j].kind = fj_drive_find("ideal");
            m.outer.K[j] = 200.0;
            m.outer.D[j] = 20.0;
        }
        m.outer.kind = FJ_OUTER_IMPEDANCE;
        m.outer.every = 100;
        m.outer.gravity = 1;
        m.outer.motion = row;
        m.outer.n_motion = 1;
        m.outer.dt = 1e-3;
        CHECK(fj_model_init(&m, &d) == FJ_OK, "init outer: %s", d.err.field);
        double xs[12] = {0.3, 0.5, 0, 0, 0.3, 0.5, 0, 0, 0, 0, 0, 0};
        CHECK(fj_data_reset(&m, &d, xs, 12) == FJ_OK, "reset outer");
        CHECK(fj_step(&m, &d, 20000) == FJ_OK, "step outer");
        double G[2], z[2] = {0, 0}, M[4], C[2], F[2];
        fj_arm_terms(&m.plant.arm, d.x, z, M, C, G, F);
        for (int j = 0; j < 2; ++j) {
            CHECK(fabs(d.x[j] - row[j]) < 1e-12, "outer: q[%d] = %.17g", j, d.x[j]);
            CHECK(fabs(d.outer.tau_d[j] - G[j]) < 1e-9, "outer: tau_d[%d] = %g, g = %g", j, d.outer.tau_d[j], G[j]);
        }
        CHECK(d.outer.n_updates == 200, "outer: %lld updates", (long long)d.outer.n_updates);
        /* the residual input: added to tau_d at the next update, zero again after a reset */
        CHECK(fj_data_reset(&m, &d, xs, 12) == FJ_OK, "reset outer");
        double tau_law[2] = {d.outer.tau_d[0], d.outer.tau_d[1]};
        d.outer.tau_res[0] = 2.0;
        CHECK(fj_step(&m, &d, 1) == FJ_OK, "step outer with a residual");
        CHECK(d.outer.tau_d[0] == tau_law[0] + 2.0 && d.outer.tau_d[1] == tau_law[1], "residual: tau_d = %.17g, %.17g",
              d.outer.tau_d[0], d.outer.tau_d[1]);
        CHECK(d.ref_ext[0].tau_d == tau_law[0] + 2.0, "residual: the drive's reference %.17g", d.ref_ext[0].tau_d);
        CHECK(fj_data_reset(&m, &d, xs, 12) == FJ_OK && d.outer.tau_res[0] == 0.0, "residual after a reset");
        m.outer.K[0] = -1.0;
        CHECK(fj_model_init(&m, &d) == FJ_EARG && strncmp(d.err.field, "outer.K[0]", 10) == 0, "K < 0: %s",
              d.err.field);
    }
    /* the trip: at the first sample k with max |i_k(t_k)| > i_peak, and the zero vector from then on */
    paper_model(&m, "dsmc");
    for (int j = 0; j < 2; ++j) {
        m.plant.inverter[j].i_peak = 0.4;
        m.plant.inverter[j].protection = FJ_PROTECT_TRIP;
    }
    CHECK(fj_model_init(&m, &d) == FJ_OK, "init trip");
    CHECK(fj_data_reset(&m, &d, x0, 12) == FJ_OK, "reset trip");
    int64_t first[2] = {-1, -1};
    for (int64_t k = 0; k < 5000; ++k) {
        for (int j = 0; j < 2; ++j)
            if (first[j] < 0 && phase_peak(&m, d.x, j) > 0.4) first[j] = k;
        fj_step(&m, &d, 1);
        for (int j = 0; j < 2; ++j)
            if (first[j] >= 0) CHECK(d.u_d[j] * d.u_d[j] + d.u_q[j] * d.u_q[j] < 1e-18, "joint %d: u after the trip", j);
    }
    for (int j = 0; j < 2; ++j) {
        CHECK(first[j] > 0 && d.inv[j].tripped && d.inv[j].trip_k == first[j], "joint %d tripped at %lld, first over "
              "at %lld", j, (long long)d.inv[j].trip_k, (long long)first[j]);
        CHECK(d.inv[j].n_blocked == 5000 - first[j], "joint %d blocked %lld", j, (long long)d.inv[j].n_blocked);
    }
}
