/* The batched lanes against the scalar engine, bit for bit (docs/batch.md §6), on every instruction set this CPU
 * has: the lane forms of the math helpers over millions of arguments and every branch, then whole runs of many
 * kinds (every drive path, inverter kind the lanes take, sensing, references, substeps, a serial arm, diverging
 * lanes, chunked stepping, resets by mask): each lane's data after fj_batch_step equals its scalar run's after
 * fj_step, field by field and bit for bit. */
#include "fj.h"
#include "fj_batch.h"
#include "fj_drive_foc.h"
#include "fj_drive_open.h"
#include "fj_paper_model.h"
#include "fjc_pwm.h"
#include "fj_math_impl.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;
#define CHECK(cond, ...)                                  \
    do {                                                  \
        if (!(cond)) {                                    \
            ++failures;                                   \
            fprintf(stderr, "FAIL %s:%d: ", __FILE__, __LINE__); \
            fprintf(stderr, __VA_ARGS__);                 \
            fprintf(stderr, "\n");                        \
        }                                                 \
    } while (0)

/* the lane units' test hooks (fj_batch_lanes.c) */
void fj_lanes_math_portable(int which, const double *x0, const double *x1, double *o1, double *o2, int64_t n);
void fj_lanes_math_avx2(int which, const double *x0, const double *x1, double *o1, double *o2, int64_t n);
void fj_lanes_math_avx512(int which, const double *x0, const double *x1, double *o1, double *o2, int64_t n);

static uint64_t rng_state = 12345;
static double urand(void) { /* (0, 1), splitmix64 */
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return ((double)(z >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}
static double uni(double lo, double hi) { return lo + (hi - lo) * urand(); }

static int same_bits(const double *a, const double *b, int64_t n) { return memcmp(a, b, sizeof(double) * n) == 0; }

/* ------------------------------------------------------------------ the math helpers */
typedef void (*math_fn)(int, const double *, const double *, double *, double *, int64_t);

static void test_math(const char *isa, math_fn f) {
    enum { N = 1 << 20 };
    double *x0 = malloc(N * sizeof(double)), *x1 = malloc(N * sizeof(double));
    double *s = malloc(N * sizeof(double)), *c = malloc(N * sizeof(double));
    double *rs = malloc(N * sizeof(double)), *rc = malloc(N * sizeof(double));
    const double specials[] = {0.0, -0.0, 1e-300, -1e-300, 524287.999, 524288.0, -524288.0, 524288.5, 1e10, -1e300,
                               INFINITY, -INFINITY, NAN, 1.5707963267948966, 3.141592653589793, 19.5, -19.5,
                               19.500000000000004, 20.0, -25.0};
    const int NS = (int)(sizeof specials / sizeof specials[0]);
    for (int which = 0; which < 4; ++which) {
        for (int i = 0; i < N; ++i) {
            const int band = i % 5;
            double a = 0.0, b = 0.0;
            switch (which) {
            case 0: /* sin/cos of x: small, large, near 2^19, huge, specials */
                b = band == 0 ? uni(-10, 10) : band == 1 ? uni(-6e5, 6e5) : band == 2 ? uni(524000, 524600)
                  : band == 3 ? uni(-1e12, 1e12) : specials[i % NS];
                break;
            case 1: /* sin/cos near x0: increments about the 1e-4 boundary */
                a = uni(-20, 20);
                b = a + (band == 0 ? uni(-1e-6, 1e-6) : band == 1 ? uni(-2e-4, 2e-4) : band == 2 ? 1e-4
                         : band == 3 ? -1e-4 : uni(-1.0, 1.0));
                break;
            case 2: /* tanh with saturation */
                b = band < 3 ? uni(-25, 25) : specials[i % NS];
                break;
            default: /* tanh near x0: increments about 0.02, arguments about +-19.5 */
                a = band == 4 ? uni(18, 21) : uni(-25, 25);
                b = a + (band == 0 ? uni(-1e-3, 1e-3) : band == 1 ? uni(-0.04, 0.04) : band == 2 ? 0.02 : -0.02);
                if (band == 4) b = specials[i % NS];
                break;
            }
            x0[i] = a;
            x1[i] = b;
            if (which == 1) fj_sincos_rr(a, &s[i], &c[i]);
            if (which == 3) s[i] = fj_tanh_sat(a);
            rs[i] = s[i], rc[i] = c[i];
            switch (which) {
            case 0: fj_sincos_rr(b, &rs[i], &rc[i]); break;
            case 1: fj_sincos_near(a, s[i], c[i], b, &rs[i], &rc[i]); break;
            case 2: rs[i] = fj_tanh_sat(b); break;
            default: rs[i] = fj_tanh_near(a, s[i], b); break;
            }
        }
        f(which, x0, x1, s, c, N);
        int64_t bad = 0;
        for (int i = 0; i < N; ++i) {
            const int eq = memcmp(&s[i], &rs[i], 8) == 0 && (which >= 2 || memcmp(&c[i], &rc[i], 8) == 0);
            if (!eq && bad++ < 3)
                fprintf(stderr, "  %s math %d: x0 %.17g x1 %.17g: lanes %.17g %.17g, scalar %.17g %.17g\n", isa, which,
                        x0[i], x1[i], s[i], c[i], rs[i], rc[i]);
        }
        CHECK(bad == 0, "%s: lane math helper %d differs from the scalar one in %lld of %d arguments", isa, which,
              (long long)bad, N);
    }
    free(x0), free(x1), free(s), free(c), free(rs), free(rc);
}

/* ------------------------------------------------------------------ the runs */
enum { MAXL = FJ_BATCH_MAX };
typedef struct {
    const char *name;
    void (*make)(fj_model *m, int lane, double *x0);
    int64_t n_samples;
} scenario;

/* the paper's robot with ctrl and every parameter of lane `lane` drawn about the paper's value */
static void paper_lane(fj_model *m, const char *ctrl, int lane, double *x0) {
    fj_paper_model(m, ctrl);
    for (int j = 0; j < 2; ++j) {
        fj_joint *jp = &m->plant.joint[j];
        jp->k *= uni(0.5, 1.5);
        jp->J *= uni(0.8, 1.2);
        jp->R *= uni(0.8, 1.2);
        jp->L *= uni(0.8, 1.2);
        jp->lambda0 *= uni(0.9, 1.1);
        jp->k_omega *= uni(0.5, 1.5);
        m->plant.arm.k_c[j] *= uni(0.5, 1.5);
        m->plant.inverter[j].U0 = uni(80.0, 200.0);
        double *w = m->drive[j].p.w;
        for (int i = 0; i < 3; ++i) w[i] *= uni(0.8, 1.2); /* the first gains of pd, dsmc, sme */
        m->ref[j].kind = FJ_REF_SINE;
        m->ref[j].a = uni(5.0, 100.0);
        m->ref[j].b = uni(1.0, 10.0);
        m->ref[j].c = uni(-1.0, 1.0);
        m->ref[j].d = uni(-5.0, 5.0);
        if (lane % 3 == 1) { /* device losses on some lanes */
            fj_inverter_loss *lo = &m->plant.inverter[j].loss;
            lo->V0 = uni(0.5, 1.5), lo->r_on = uni(0.01, 0.1), lo->E_sw = uni(1e-5, 1e-4);
            lo->U_ref = 300.0, lo->I_ref = 20.0;
        }
    }
    m->plant.arm.M2 *= uni(0.7, 1.3);
    m->record_every = 1 + (lane * 37) % 150;
    m->t_steady = uni(0.0, 0.02);
    const double x[12] = {-M_PI / 2 + uni(-0.2, 0.2), uni(-0.2, 0.2), uni(-1, 1), uni(-1, 1), 0, 0, 0, 0, 0, 0, 0, 0};
    memcpy(x0, x, sizeof x);
    x0[4] = x0[0] + uni(-1e-3, 1e-3), x0[5] = x0[1] + uni(-1e-3, 1e-3);
}
static void mk_dsmc(fj_model *m, int l, double *x0) { paper_lane(m, "dsmc", l, x0); }
static void mk_sme(fj_model *m, int l, double *x0) { paper_lane(m, "sme", l, x0); }
static void mk_pd(fj_model *m, int l, double *x0) { paper_lane(m, "pd", l, x0); }
/* step references at random times, two substeps per sample */
static void mk_pd_steps(fj_model *m, int l, double *x0) {
    paper_lane(m, "pd", l, x0);
    m->n_sub = 2;
    for (int j = 0; j < 2; ++j) {
        m->ref[j].kind = FJ_REF_STEP;
        m->ref[j].b = uni(0.0, 0.004);
    }
}
/* each lane its own kind of reference (step, sine, table, external): the lane-by-lane path */
static double ref_table[4 * 50];
static void mk_refs_mixed(fj_model *m, int l, double *x0) {
    paper_lane(m, "sme", l, x0);
    for (int j = 0; j < 2; ++j) {
        const int kind = (l + j) % 4;
        m->ref[j].kind = kind;
        if (kind == FJ_REF_TABLE) {
            m->ref[j].table = ref_table, m->ref[j].n_table = 50, m->ref[j].t0 = 1e-4, m->ref[j].dt = 1e-4;
        }
    }
}
/* the zero-voltage drive through the averaged inverter (a drive without lanes), three substeps */
static void mk_short(fj_model *m, int l, double *x0) {
    paper_lane(m, "dsmc", l, x0);
    m->n_sub = 3;
    for (int j = 0; j < 2; ++j) m->drive[j].kind = fj_drive_find("short");
    x0[2] = 5.0, x0[3] = -3.0; /* spinning: back-EMF currents */
}
/* FOC on the PWM carrier's averaged model at the update rate (the drive and inverter lane by lane) */
static void mk_foc_avg(fj_model *m, int l, double *x0) {
    paper_lane(m, "pd", l, x0);
    m->T_s = 25e-6;
    m->record_every = 1 + l % 5;
    for (int j = 0; j < 2; ++j) {
        fjc_pd_params pd;
        memcpy(&pd, &m->drive[j].p, sizeof pd);
        fj_foc_drive_params *f = (fj_foc_drive_params *)&m->drive[j].p;
        memset(f, 0, sizeof *f);
        m->drive[j].kind = fj_drive_find("foc");
        fj_inverter *inv = &m->plant.inverter[j];
        inv->kind = FJ_INV_PWM_AVERAGED;
        inv->f_pwm = 20000.0;
        inv->updates = 2;
        inv->dead_time = l % 2 ? 1e-6 : 0.0;
        f->modulation = FJC_MOD_SVPWM;
        f->outer = FJ_FOC_OUTER_PD;
        f->pd = pd;
        f->foc.R = m->plant.joint[j].R;
        f->foc.L = m->plant.joint[j].L;
        f->foc.lambda0 = m->plant.joint[j].lambda0;
        f->foc.bandwidth = 2000.0 * M_PI;
    }
}
/* damped joints: the n-joint path with the arm table's planar entry, lane by lane */
static void mk_damped(fj_model *m, int l, double *x0) {
    paper_lane(m, "dsmc", l, x0);
    for (int j = 0; j < 2; ++j) m->plant.joint[j].d = uni(1.0, 50.0);
}
/* the sensing layer (noise, encoders, ADCs, a Levant differentiator, a delay), lane by lane */
static void mk_sensing(fj_model *m, int l, double *x0) {
    paper_lane(m, "sme", l, x0);
    for (int j = 0; j < 2; ++j) {
        fj_sensing *s = &m->sensing[j];
        s->kind = FJ_SENSE_MODEL;
        s->seed = 100 + (uint64_t)l;
        s->torque = l % 2 ? FJ_TORQUE_SENSOR : FJ_TORQUE_ENCODERS;
        s->tau_std = 0.01, s->tau_res = 1e-3;
        s->link_bits = 20, s->motor_bits = 18;
        s->current = FJ_CURRENT_PHASE;
        s->i_std = 0.01, s->i_range = 80.0, s->i_bits = 14;
        s->angle = FJ_ANGLE_ENCODER;
        s->delay = l % 3 == 0;
        s->deriv = FJ_DERIV_LEVANT;
        s->diff.order = 2;
        s->diff.L = 5e9;
    }
}
/* a serial arm of three z-axis joints (frames turned by multiples of 90 degrees), DSMC on each */
static void mk_serial(fj_model *m, int l, double *x0) {
    fj_model p;
    paper_lane(&p, "dsmc", l, x0);
    memset(m, 0, sizeof *m);
    m->T_s = 1e-6, m->n_sub = 1, m->record_every = p.record_every, m->t_steady = p.t_steady;
    fj_arm *a = &m->plant.arm;
    const int n = 3;
    m->plant.n = n;
    a->kind = FJ_ARM_SERIAL, a->n = n, a->algo = FJ_SERIAL_ABA, a->eps_c = 0.01;
    a->gravity[2] = -9.81;
    for (int i = 0; i < n; ++i) {
        /* joint 1's frame turned by 90 degrees about x (a signed permutation: the rotation by index shuffles),
         * joint 2's by 0.5 rad (the full rotation matrix) */
        static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, RX[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};
        const double c5 = cos(0.5), s5 = sin(0.5);
        const double RG[9] = {1, 0, 0, 0, c5, -s5, 0, s5, c5};
        memcpy(a->R0[i], i == 1 ? RX : i == 2 ? RG : I3, sizeof I3);
        a->p0[i][0] = i ? uni(0.2, 0.4) : 0.0, a->p0[i][2] = i ? 0.0 : 0.3;
        a->axis[i][2] = 1.0;
        a->mass[i] = uni(1.0, 4.0);
        a->com[i][0] = uni(0.05, 0.2), a->com[i][1] = uni(-0.02, 0.02);
        a->inertia[i][0] = a->inertia[i][3] = a->inertia[i][5] = uni(0.01, 0.05);
        a->k_v[i] = uni(0.5, 1.5), a->k_c[i] = uni(0.2, 0.8);
        m->plant.joint[i] = p.plant.joint[i % 2];
        m->plant.inverter[i] = p.plant.inverter[i % 2];
        m->drive[i] = p.drive[i % 2];
        m->ref[i] = p.ref[i % 2];
    }
    double x[18] = {0};
    for (int i = 0; i < n; ++i) x[i] = uni(-0.5, 0.5), x[2 * n + i] = x[i] + uni(-1e-3, 1e-3);
    memcpy(x0, x, sizeof x);
}
/* the same arm by CRBA + Cholesky: the n-joint path with the arm's forward dynamics lane by lane */
static void mk_serial_crba(fj_model *m, int l, double *x0) {
    mk_serial(m, l, x0);
    m->plant.arm.algo = FJ_SERIAL_CRBA;
}
/* ------------------------------------------------------------------ the over-current protection
 * A rated peak current on each inverter with the protection `prot` (-1: trip, clamp and off mixed across the lanes
 * and joints); the ratings drawn so that some lanes pass them early, some late and some never, and every fourth
 * lane without a rating (its inverter not checked). */
static void protect(fj_model *m, int l, int prot, double lo, double hi) {
    for (int j = 0; j < m->plant.n; ++j) {
        fj_inverter *inv = &m->plant.inverter[j];
        inv->i_peak = (l + j) % 4 == 3 ? 0.0 : uni(lo, hi);
        inv->protection = prot >= 0 ? prot : (l + 2 * j) % 3;
    }
}
static void mk_trip(fj_model *m, int l, double *x0) {
    paper_lane(m, "dsmc", l, x0);
    protect(m, l, FJ_PROTECT_TRIP, 0.5, 12.0);
}
static void mk_clamp(fj_model *m, int l, double *x0) {
    paper_lane(m, "sme", l, x0);
    protect(m, l, FJ_PROTECT_CLAMP, 0.5, 12.0);
}
static void mk_off(fj_model *m, int l, double *x0) {
    paper_lane(m, "pd", l, x0);
    protect(m, l, FJ_PROTECT_OFF, 0.5, 12.0);
}
/* the averaged inverter under an open-loop dq ramp (a drive without lanes), the protections mixed */
static double dq_ramp[4 * 2] = {0.0, 0.0, 0.0, 0.0, 3e-3, -20.0, 150.0, 0.0};
static void mk_protect_avg(fj_model *m, int l, double *x0) {
    paper_lane(m, "dsmc", l, x0);
    for (int j = 0; j < 2; ++j) {
        m->drive[j].kind = fj_drive_find("open_dq");
        fj_open_params *op = (fj_open_params *)&m->drive[j].p;
        memset(op, 0, sizeof *op);
        op->table = dq_ramp, op->n_table = 2;
    }
    protect(m, l, -1, 0.5, 15.0);
}
/* FOC on the PWM carrier's averaged model, the protections mixed */
static void mk_protect_foc(fj_model *m, int l, double *x0) {
    mk_foc_avg(m, l, x0);
    protect(m, l, -1, 0.2, 8.0);
}

/* ------------------------------------------------------------------ the outer loop
 * joint impedance with gravity compensation and feed-forward around a motion (rows of q_d, q_dot_d, q_ddot_d every
 * 1e-4 s), updated every `every` samples; each lane its own gains */
static double motion2[40 * 6], motion3[40 * 9];
static void motion_table(double *rows, int n, const double *q0) {
    for (int i = 0; i < 40; ++i) {
        const double t = 1e-4 * i, w = 2.0 * M_PI * 150.0;
        for (int j = 0; j < n; ++j) {
            const double a = 0.05 * (j + 1);
            rows[3 * n * i + j] = q0[j] + a * sin(w * t);
            rows[3 * n * i + n + j] = a * w * cos(w * t);
            rows[3 * n * i + 2 * n + j] = -a * w * w * sin(w * t);
        }
    }
}
static void outer_on(fj_model *m, double *rows, int64_t every) {
    fj_outer *o = &m->outer;
    o->kind = FJ_OUTER_IMPEDANCE;
    o->every = every;
    o->gravity = 1;
    o->feedforward = 1;
    for (int j = 0; j < m->plant.n; ++j) o->K[j] = uni(50.0, 400.0), o->D[j] = uni(1.0, 20.0);
    o->motion = rows, o->n_motion = 40, o->t0 = 0.0, o->dt = 1e-4;
}
static void mk_outer(fj_model *m, int l, double *x0) {
    paper_lane(m, "dsmc", l, x0);
    outer_on(m, motion2, 23);
}
/* the outer loop over FOC on the PWM carrier's averaged model (its drive at the carrier's updates, lane by lane), the
 * protections mixed */
static void mk_outer_foc(fj_model *m, int l, double *x0) {
    mk_foc_avg(m, l, x0);
    outer_on(m, motion2, 8);
    protect(m, l, -1, 1.0, 60.0);
}
/* a robot doing a task: a serial arm under the outer loop, its inverters protected */
static void mk_task(fj_model *m, int l, double *x0) {
    mk_serial(m, l, x0);
    outer_on(m, motion3, 17);
    protect(m, l, -1, 0.5, 10.0);
}

/* some lanes diverge (a spring far too stiff for the step: RK4 is unstable), the others go on */
static void mk_diverge(fj_model *m, int l, double *x0) {
    paper_lane(m, "dsmc", l, x0);
    if (l % 3 == 2) m->plant.joint[l % 2].k = uni(5e13, 5e14);
}

static const scenario SCENARIOS[] = {
    {"dsmc", mk_dsmc, 6000},       {"sme", mk_sme, 6000},         {"pd", mk_pd, 6000},
    {"pd steps, n_sub 2", mk_pd_steps, 3000}, {"mixed references", mk_refs_mixed, 3000},
    {"short, averaged, n_sub 3", mk_short, 3000}, {"foc, pwm averaged", mk_foc_avg, 800},
    {"damped joints", mk_damped, 3000}, {"sensing", mk_sensing, 3000}, {"serial arm", mk_serial, 2000},
    {"serial arm, CRBA", mk_serial_crba, 1000},
    {"diverging lanes", mk_diverge, 3000},
    {"protection: trip", mk_trip, 6000}, {"protection: clamp", mk_clamp, 6000}, {"protection: off", mk_off, 3000},
    {"protection, averaged inverter", mk_protect_avg, 3000}, {"protection, pwm averaged", mk_protect_foc, 800},
    {"outer loop", mk_outer, 3000}, {"outer loop, protection, pwm averaged", mk_outer_foc, 800},
    {"task: serial arm, outer loop, protection", mk_task, 2000},
};

static int same_inv(const fj_inverter_state *a, const fj_inverter_state *b) {
    return memcmp(a->s, b->s, 3) == 0 && memcmp(a->sign_i, b->sign_i, 3) == 0 && memcmp(a->leg, b->leg, 3) == 0 &&
           a->leg_valid == b->leg_valid && same_bits(a->duty_next, b->duty_next, 3) &&
           same_bits(a->duty, b->duty, 3) && same_bits(a->duty_prev, b->duty_prev, 3) &&
           same_bits(&a->cos_e, &b->cos_e, 1) && same_bits(&a->sin_e, &b->sin_e, 1) && a->n_bp == b->n_bp &&
           same_bits(a->bp, b->bp, a->n_bp) && same_bits(a->v, b->v, 3) && same_bits(&a->p_loss, &b->p_loss, 1) &&
           same_bits(&a->peak_i, &b->peak_i, 1) && a->n_over == b->n_over && a->n_blocked == b->n_blocked &&
           a->tripped == b->tripped && a->trip_k == b->trip_k && same_bits(&a->trip_i, &b->trip_i, 1);
}

/* lane data a equals scalar data b, bit for bit; names the first field that differs */
static const char *diff_data(const fj_model *m, const fj_data *a, const fj_data *b) {
    const int n = m->n;
    if (a->k != b->k) return "k";
    if (!same_bits(&a->t, &b->t, 1)) return "t";
    if (!same_bits(a->x, b->x, m->nx)) return "x";
    for (int j = 0; j < n; ++j) {
        if (memcmp(&a->acc[j], &b->acc[j], sizeof(fj_accum)) != 0) return "acc";
        if (memcmp(a->out[j].s, b->out[j].s, 3) != 0 || !same_bits(&a->out[j].sigma_d, &b->out[j].sigma_d, 4))
            return "out";
        if (!same_bits(&a->cmd[j].u_d, &b->cmd[j].u_d, 5) || a->cmd[j].clipped != b->cmd[j].clipped) return "cmd";
        if (memcmp(&a->drive[j], &b->drive[j], sizeof(fj_drive_state)) != 0) return "drive state";
        if (!same_inv(&a->inv[j], &b->inv[j])) return "inverter state";
        if (memcmp(&a->sens[j], &b->sens[j], sizeof(fj_sensor_state)) != 0) return "sensing state";
        if (!same_bits(&a->u_d[j], &b->u_d[j], 1) || !same_bits(&a->u_q[j], &b->u_q[j], 1)) return "u_dq";
        if (!same_bits(&a->ref_ext[j].tau_d, &b->ref_ext[j].tau_d, 4)) return "ref_ext";
    }
    if (!same_bits(a->outer.tau_d, b->outer.tau_d, n) || a->outer.n_updates != b->outer.n_updates) return "outer";
    if (a->rec_count != b->rec_count) return "rec_count";
    if (!same_bits(a->rec, b->rec, a->rec_count * FJ_NREC * n)) return "records";
    if (!same_bits(&a->fail_t, &b->fail_t, 1) || a->fail_k != b->fail_k || a->fail_src != b->fail_src) return "fail";
    if (!same_bits(a->fail_x, b->fail_x, m->nx) || !same_bits(a->fail_x_prev, b->fail_x_prev, m->nx))
        return "fail_x";
    return NULL;
}

typedef struct {
    fj_model m[MAXL];
    fj_data d[MAXL], s[MAXL]; /* lanes, scalar */
    double x0[MAXL][FJ_MAX_STATE];
    fj_status st[MAXL];
    fj_batch b;
} bench;

static void build(bench *B, const scenario *sc, int n_lanes, int64_t cap) {
    for (int l = 0; l < n_lanes; ++l) {
        sc->make(&B->m[l], l, B->x0[l]);
        memset(&B->d[l], 0, sizeof(fj_data));
        memset(&B->s[l], 0, sizeof(fj_data));
        B->d[l].rec = calloc((size_t)cap * FJ_NREC * FJ_MAX_JOINTS, sizeof(double));
        B->s[l].rec = calloc((size_t)cap * FJ_NREC * FJ_MAX_JOINTS, sizeof(double));
        B->d[l].rec_capacity = B->s[l].rec_capacity = cap;
        const fj_status st = fj_model_init(&B->m[l], &B->d[l]);
        CHECK(st == FJ_OK, "%s lane %d: fj_model_init: %s = %g", sc->name, l, B->d[l].err.field, B->d[l].err.value);
        fj_data_reset(&B->m[l], &B->d[l], B->x0[l], 6 * B->m[l].n);
        fj_data_reset(&B->m[l], &B->s[l], B->x0[l], 6 * B->m[l].n);
    }
}
static void unbuild(bench *B, int n_lanes) {
    for (int l = 0; l < n_lanes; ++l) free(B->d[l].rec), free(B->s[l].rec);
}

static void compare(bench *B, const char *isa, const char *what, int n_lanes) {
    for (int l = 0; l < n_lanes; ++l) {
        const char *f = diff_data(&B->m[l], &B->d[l], &B->s[l]);
        CHECK(!f, "%s, %s: lane %d of %d differs from its scalar run in %s (k %lld vs %lld)", isa, what, l, n_lanes,
              f, (long long)B->d[l].k, (long long)B->s[l].k);
        CHECK(B->b.status[l] == B->st[l], "%s, %s: lane %d status %d, scalar %d", isa, what, l, B->b.status[l],
              B->st[l]);
    }
}

/* the protection scenarios do what they are for: lanes that trip at different samples and lanes that do not, samples
 * clamped, samples over the rating only counted (checked on the scalar runs, which the lanes equal) */
static void check_protection(const bench *B, const char *name, int n_lanes) {
    int tripped = 0, untripped = 0, clamped = 0, unclamped = 0, counted = 0, trip_ks = 0;
    int64_t ks[MAXL * FJ_MAX_JOINTS];
    for (int l = 0; l < n_lanes; ++l)
        for (int j = 0; j < B->m[l].n; ++j) {
            const fj_inverter_state *is = &B->s[l].inv[j];
            const fj_inverter *inv = &B->m[l].plant.inverter[j];
            if (!(inv->i_peak > 0.0)) {
                CHECK(is->n_over == 0 && is->n_blocked == 0 && !is->tripped, "%s: lane %d without a rating checked",
                      name, l);
                continue;
            }
            if (inv->protection == FJ_PROTECT_TRIP) {
                tripped += is->tripped, untripped += !is->tripped;
                int seen = 0;
                for (int i = 0; is->tripped && i < trip_ks; ++i) seen |= ks[i] == is->trip_k;
                if (is->tripped && !seen) ks[trip_ks++] = is->trip_k;
            }
            if (inv->protection == FJ_PROTECT_CLAMP) clamped += is->n_blocked > 0, unclamped += is->n_blocked == 0;
            if (inv->protection == FJ_PROTECT_OFF) {
                counted += is->n_over > 0;
                CHECK(is->n_blocked == 0, "%s: lane %d blocked with the protection off", name, l);
            }
        }
    const int trip = strstr(name, "clamp") == NULL && strstr(name, "off") == NULL;
    const int clamp = strstr(name, "trip") == NULL && strstr(name, "off") == NULL;
    if (trip)
        CHECK(tripped >= 2 && untripped >= 1 && trip_ks >= 2, "%s: %d inverters tripped (at %d samples), %d did not",
              name, tripped, trip_ks, untripped);
    if (clamp) CHECK(clamped >= 1 && unclamped >= 1, "%s: %d inverters clamped, %d not", name, clamped, unclamped);
    if (strstr(name, "off")) CHECK(counted >= 1, "%s: no sample over the rating counted", name);
    printf("  %s: %d tripped (%d distinct samples), %d under the rating; %d clamped, %d not; %d off and over\n",
           name, tripped, trip_ks, untripped, clamped, unclamped, counted);
}

static void test_runs(const char *isa_name, int isa) {
    static bench B;
    fj_model *mp[MAXL];
    fj_data *dp[MAXL];
    for (int l = 0; l < MAXL; ++l) mp[l] = &B.m[l], dp[l] = &B.d[l];
    for (size_t i = 0; i < sizeof SCENARIOS / sizeof SCENARIOS[0]; ++i) {
        const scenario *sc = &SCENARIOS[i];
        const int n_lanes = i % 2 ? 11 : 16; /* 11: the last group padded */
        rng_state = 1000 + i;
        build(&B, sc, n_lanes, sc->n_samples + 8);
        fj_error err;
        fj_status st = fj_batch_init(&B.b, mp, dp, n_lanes, isa, &err);
        CHECK(st == FJ_OK, "%s, %s: fj_batch_init: %s = %g", isa_name, sc->name, err.field, err.value);
        if (st != FJ_OK) {
            unbuild(&B, n_lanes);
            continue;
        }
        /* in three chunks, the scalar runs in one call each */
        const int64_t n = sc->n_samples, c1 = n / 3, c2 = n / 3 + 7;
        fj_batch_step(&B.b, c1);
        fj_batch_step(&B.b, c2);
        st = fj_batch_step(&B.b, n - c1 - c2);
        int any_bad = 0;
        for (int l = 0; l < n_lanes; ++l) {
            B.st[l] = fj_step(&B.m[l], &B.s[l], n);
            any_bad |= B.st[l] != FJ_OK;
        }
        CHECK(st == (any_bad ? FJ_ENONFINITE : FJ_OK), "%s, %s: fj_batch_step returned %d", isa_name, sc->name, st);
        compare(&B, isa_name, sc->name, n_lanes);
        if (strcmp(sc->name, "diverging lanes") == 0) CHECK(any_bad, "%s: no lane diverged", sc->name);
        if (strstr(sc->name, "protection") && isa == FJ_ISA_PORTABLE) check_protection(&B, sc->name, n_lanes);
        if (B.m[0].outer.kind != FJ_OUTER_NONE)
            for (int l = 0; l < n_lanes; ++l)
                CHECK(B.s[l].outer.n_updates == (n + B.m[l].outer.every - 1) / B.m[l].outer.every,
                      "%s: lane %d made %lld outer updates", sc->name, l, (long long)B.s[l].outer.n_updates);
        /* reset some lanes by mask with new initial states: they start over, the others go on */
        const uint32_t mask = 0x5u;
        double x0s[MAXL * FJ_MAX_STATE];
        for (int l = 0; l < n_lanes; ++l) {
            for (int k = 0; k < 6 * B.m[l].n; ++k) x0s[l * 6 * B.m[l].n + k] = B.x0[l][k];
            if ((mask >> l) & 1u) {
                fj_data_reset(&B.m[l], &B.s[l], B.x0[l], 6 * B.m[l].n);
                B.s[l].rec_count = 0;
            }
        }
        st = fj_batch_reset(&B.b, mask, x0s, 6 * B.m[0].n);
        CHECK(st == FJ_OK, "%s, %s: fj_batch_reset: %s", isa_name, sc->name, B.b.err.field);
        for (int l = 0; l < n_lanes; ++l)
            if ((mask >> l) & 1u) B.d[l].rec_count = 0;
        fj_batch_step(&B.b, 500);
        for (int l = 0; l < n_lanes; ++l) {
            if (B.st[l] != FJ_OK && !((mask >> l) & 1u)) continue; /* stopped and not reset: not stepped */
            B.st[l] = fj_step(&B.m[l], &B.s[l], 500);
        }
        compare(&B, isa_name, "after a reset by mask", n_lanes);
        unbuild(&B, n_lanes);
    }
}

/* external references set per lane between calls (the stepping API of a vector environment) */
static void test_external(const char *isa_name, int isa) {
    static bench B;
    fj_model *mp[MAXL];
    fj_data *dp[MAXL];
    for (int l = 0; l < MAXL; ++l) mp[l] = &B.m[l], dp[l] = &B.d[l];
    const scenario sc = {"external", mk_sme, 0};
    rng_state = 77;
    build(&B, &sc, 8, 1000);
    for (int l = 0; l < 8; ++l) { /* both joints the same sine: fj_step evaluates it once */
        B.m[l].ref[1] = B.m[l].ref[0];
        fj_model_init(&B.m[l], &B.d[l]);
        fj_data_reset(&B.m[l], &B.d[l], B.x0[l], 12);
        fj_data_reset(&B.m[l], &B.s[l], B.x0[l], 12);
    }
    fj_error err;
    CHECK(fj_batch_init(&B.b, mp, dp, 8, isa, &err) == FJ_OK, "external: %s", err.field);
    for (int step = 0; step < 10; ++step) {
        /* some joints of some lanes external, the others keep their sine (the joints share it until then) */
        for (int l = 0; l < 8; ++l)
            for (int j = 0; j < 2; ++j) {
                if ((l + j + step) % 3 == 0) continue;
                fjc_ref r = {uni(-20, 20), uni(-100, 100), 0.0, 0.0};
                B.m[l].ref[j].kind = FJ_REF_EXTERNAL;
                B.d[l].ref_ext[j] = B.s[l].ref_ext[j] = r;
            }
        fj_batch_step(&B.b, 50);
        for (int l = 0; l < 8; ++l) B.st[l] = fj_step(&B.m[l], &B.s[l], 50);
    }
    compare(&B, isa_name, "external references", 8);
    unbuild(&B, 8);
}

/* under an outer loop, a lane whose state is not finite when a call starts: fj_step makes the loop's update first if
 * the sample is an update instant, and checks nothing when no sample is asked for */
static void test_outer_entry(const char *isa_name, int isa) {
    static bench B;
    fj_model *mp[MAXL];
    fj_data *dp[MAXL];
    for (int l = 0; l < MAXL; ++l) mp[l] = &B.m[l], dp[l] = &B.d[l];
    const scenario sc = {"outer entry", mk_outer, 0};
    rng_state = 91;
    build(&B, &sc, 5, 400);
    fj_error err;
    CHECK(fj_batch_init(&B.b, mp, dp, 5, isa, &err) == FJ_OK, "outer entry: %s", err.field);
    const int64_t every = B.m[0].outer.every;
    fj_batch_step(&B.b, 2 * every);
    for (int l = 0; l < 5; ++l) B.st[l] = fj_step(&B.m[l], &B.s[l], 2 * every);
    B.d[1].x[0] = B.s[1].x[0] = NAN; /* at an update instant */
    CHECK(fj_batch_step(&B.b, 0) == FJ_OK, "outer entry: 0 samples checks nothing");
    for (int l = 0; l < 5; ++l) B.st[l] = fj_step(&B.m[l], &B.s[l], 0);
    compare(&B, isa_name, "outer loop, 0 samples", 5);
    fj_batch_step(&B.b, 3);
    for (int l = 0; l < 5; ++l) B.st[l] = fj_step(&B.m[l], &B.s[l], 3);
    B.d[3].x[1] = B.s[3].x[1] = INFINITY; /* between update instants */
    fj_batch_step(&B.b, every);
    for (int l = 0; l < 5; ++l)
        if (B.st[l] == FJ_OK) B.st[l] = fj_step(&B.m[l], &B.s[l], every);
    CHECK(B.st[1] == FJ_ENONFINITE && B.st[3] == FJ_ENONFINITE && B.st[0] == FJ_OK, "outer entry: statuses");
    compare(&B, isa_name, "outer loop, a non-finite state at entry", 5);
    unbuild(&B, 5);
}

/* what the lanes refuse, and the structure key */
static void test_refusals(void) {
    static fj_model m[2];
    static fj_data d[2];
    double x0[12];
    mk_dsmc(&m[0], 0, x0);
    mk_pd(&m[1], 1, x0);
    for (int l = 0; l < 2; ++l) {
        fj_model_init(&m[l], &d[l]);
        fj_data_reset(&m[l], &d[l], x0, 12);
    }
    fj_model *mp[2] = {&m[0], &m[1]};
    fj_data *dp[2] = {&d[0], &d[1]};
    static fj_batch b;
    fj_error err;
    CHECK(fj_batch_init(&b, mp, dp, 2, FJ_ISA_AUTO, &err) == FJ_EARG && strstr(err.field, "lane[1].structure"),
          "a dsmc and a pd lane must not share a batch: %s", err.field);
    int64_t k0[FJ_BATCH_KEY_MAX], k1[FJ_BATCH_KEY_MAX];
    const int n0 = fj_batch_key(&m[0], k0, FJ_BATCH_KEY_MAX), n1 = fj_batch_key(&m[1], k1, FJ_BATCH_KEY_MAX);
    CHECK(n0 > 0 && n0 == n1 && memcmp(k0, k1, 8 * n0) != 0, "keys of dsmc and pd must differ");
    CHECK(fj_batch_key(&m[0], k0, 3) == -1, "a short key buffer gives -1");
    /* exact PWM is refused, with the reason */
    mk_foc_avg(&m[0], 0, x0);
    m[0].T_s = 1e-6;
    m[0].plant.inverter[0].kind = FJ_INV_PWM;
    m[0].plant.inverter[1].kind = FJ_INV_PWM;
    CHECK(fj_model_init(&m[0], &d[0]) == FJ_OK, "pwm model: %s", d[0].err.field);
    CHECK(!fj_batch_supports(&m[0], &err) && strstr(err.field, "inverter[0].kind = pwm"), "pwm refused: %s",
          err.field);
    /* an outer loop and the over-current protection run in lanes; the loop's period is part of the structure, and
     * the planar arm under it takes the n-joint path */
    mk_task(&m[0], 0, x0);
    CHECK(fj_model_init(&m[0], &d[0]) == FJ_OK, "task model: %s", d[0].err.field);
    CHECK(fj_batch_supports(&m[0], &err), "an outer loop and protected inverters run in lanes: %s", err.field);
    mk_outer(&m[0], 0, x0);
    mk_outer(&m[1], 1, x0);
    m[1].outer.every = 24;
    for (int l = 0; l < 2; ++l) CHECK(fj_model_init(&m[l], &d[l]) == FJ_OK, "outer model: %s", d[l].err.field);
    fj_batch_key(&m[0], k0, FJ_BATCH_KEY_MAX);
    fj_batch_key(&m[1], k1, FJ_BATCH_KEY_MAX);
    CHECK(memcmp(k0, k1, 8 * (size_t)fj_batch_key(&m[0], k0, FJ_BATCH_KEY_MAX)) != 0,
          "outer loops of other periods must not share a batch");
    CHECK(k0[3] == 0, "the planar arm under an outer loop: not the fast path");
    mk_dsmc(&m[1], 1, x0);
    fj_model_init(&m[1], &d[1]);
    fj_batch_key(&m[1], k1, FJ_BATCH_KEY_MAX);
    CHECK(k1[3] == 1 && memcmp(k0, k1, 8 * (size_t)n0) != 0, "with and without an outer loop: other structures");
    /* the ideal drive is refused, with the reason */
    mk_dsmc(&m[0], 0, x0);
    m[0].drive[1].kind = fj_drive_find("ideal");
    CHECK(fj_model_init(&m[0], &d[0]) == FJ_OK, "ideal model: %s", d[0].err.field);
    CHECK(!fj_batch_supports(&m[0], &err) && strstr(err.field, "ideal"), "ideal refused: %s", err.field);
    CHECK(fj_batch_init(&b, mp, dp, 0, FJ_ISA_AUTO, &err) == FJ_EARG && strstr(err.field, "n_lanes"), "0 lanes");
    CHECK(fj_batch_init(&b, mp, dp, 1, 99, &err) == FJ_EARG && strstr(err.field, "isa"), "unknown isa");
    fj_data_reset(&m[1], &d[1], x0, 12);
    d[1].magic = 0;
    fj_model *mq[1] = {&m[1]};
    fj_data *dq[1] = {&d[1]};
    CHECK(fj_batch_init(&b, mq, dq, 1, FJ_ISA_AUTO, &err) == FJ_EINIT && strstr(err.field, "lane[0].data"),
          "an unreset lane: %s", err.field);
}

int main(void) {
    for (int i = 0; i < 50; ++i) { /* the mixed-reference table */
        ref_table[4 * i] = 50.0 * sin(0.3 * i);
        ref_table[4 * i + 1] = 15.0 * cos(0.3 * i);
    }
    const double q2[2] = {-M_PI / 2, 0.0}, q3[3] = {0.0, 0.0, 0.0};
    motion_table(motion2, 2, q2);
    motion_table(motion3, 3, q3);
    struct {
        const char *name;
        int isa;
        math_fn f;
    } isas[] = {{"portable", FJ_ISA_PORTABLE, fj_lanes_math_portable},
                {"avx2", FJ_ISA_AVX2, fj_lanes_math_avx2},
                {"avx512", FJ_ISA_AVX512, fj_lanes_math_avx512}};
    int ran = 0;
    for (int i = 0; i < 3; ++i) {
        fj_error err;
        static fj_model m;
        static fj_data d;
        double x0[12];
        mk_dsmc(&m, 0, x0);
        fj_model_init(&m, &d);
        fj_data_reset(&m, &d, x0, 12);
        fj_model *mp[1] = {&m};
        fj_data *dp[1] = {&d};
        static fj_batch b;
        if (fj_batch_init(&b, mp, dp, 1, isas[i].isa, &err) != FJ_OK) {
            printf("test_batch: %s not available on this CPU, skipped\n", isas[i].name);
            continue;
        }
        ++ran;
        test_math(isas[i].name, isas[i].f);
        test_runs(isas[i].name, isas[i].isa);
        test_external(isas[i].name, isas[i].isa);
        test_outer_entry(isas[i].name, isas[i].isa);
        printf("test_batch: %s (%d lanes per vector) checked\n", isas[i].name, fj_batch_width(isas[i].isa));
    }
    CHECK(ran >= 1, "no instruction set ran");
    test_refusals();
    if (failures) {
        fprintf(stderr, "%d failure(s)\n", failures);
        return 1;
    }
    printf("test_batch: all passed\n");
    return 0;
}
