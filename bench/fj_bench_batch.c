/* Benchmark of the batched lanes against the scalar engine (docs/batch.md §7), in one process: the paper's robot
 * (2 joints, RK4, switched inverter, case (c) of the study: tau_d = 100 sin(2 pi 4 t) N m, T_s = 1 us, one record row
 * every 100 samples) with DSMC, SME and PD, 16 lanes whose parameters are drawn about the paper's (stiffness, J, R,
 * L, lambda0 +-10 %, as a Monte Carlo sweep draws them); and the robot doing a task with DSMC (`dsmc+task`): the
 * outer loop at 1 kHz (joint impedance with gravity compensation and feed-forward, gains drawn per lane) around a
 * motion of its own per lane (0.05 to 0.15 rad, 2 Hz sines about the hanging pose, a row every 1 ms), every
 * inverter's over-current protection checking every sample (rated 40 to 60 A, trip). For each workload and each
 * instruction set the CPU has, the
 * same 16 runs are timed scalar (fj_step, one run after the other) and batched (fj_batch_step), interleaved:
 * `repetitions` rounds of scalar then batched, each round from the initial states; the best thread CPU time of each
 * (CLOCK_THREAD_CPUTIME_ID, insensitive to other load on a shared machine) gives the ratio. Prints one line per drive
 * and instruction set:
 *
 *   dsmc avx512: scalar 168.2 ns/sample, batched 36.1 ns/sample per lane, 4.66x
 *
 * and checks that every lane's final state is the scalar run's, bit for bit (exit status 1 otherwise).
 *
 *   usage: fj_bench_batch [n_samples = 200000] [repetitions = 3] [dsmc|sme|pd|dsmc+task] [isa]
 * (an instruction set as fourth argument runs only its batched lanes, without the scalar runs: for a profiler) */
#define _POSIX_C_SOURCE 199309L
#include "fj.h"
#include "fj_batch.h"
#include "fj_paper_model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

enum { B = 16 };

static double cpu_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static uint64_t rs = 2024;
static double uni(double lo, double hi) {
    uint64_t z = (rs += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return lo + (hi - lo) * (((double)(z >> 11) + 0.5) * (1.0 / 9007199254740992.0));
}

static fj_model m[B];
static fj_data d[B], s[B];
static fj_batch b;

static int batched_only = 0; /* a profiler's run: the batched lanes only */

/* the task workload: each lane's motion (rows of q_d, q_dot_d, q_ddot_d every 1 ms, 2 joints) */
enum { TASK_ROWS = 1024 };
static double motion[B][TASK_ROWS * 6];
static void task_lane(fj_model *ml, int l, int64_t n) {
    fj_outer *o = &ml->outer;
    o->kind = FJ_OUTER_IMPEDANCE;
    o->every = 1000;
    o->gravity = o->feedforward = 1;
    int64_t rows = n / 1000 + 2;
    rows = rows > TASK_ROWS ? TASK_ROWS : rows;
    const double q0[2] = {-M_PI / 2, 0.0}, w = 2.0 * M_PI * 2.0;
    double a[2];
    for (int j = 0; j < 2; ++j) {
        o->K[j] = uni(200.0, 400.0), o->D[j] = uni(5.0, 15.0), a[j] = uni(0.05, 0.15);
        fj_inverter *inv = &ml->plant.inverter[j];
        inv->i_peak = uni(40.0, 60.0);
        inv->protection = FJ_PROTECT_TRIP;
    }
    for (int64_t i = 0; i < rows; ++i) {
        const double t = 1e-3 * (double)i;
        double *r = motion[l] + 6 * i;
        for (int j = 0; j < 2; ++j) {
            r[j] = q0[j] + a[j] * sin(w * t);
            r[2 + j] = a[j] * w * cos(w * t);
            r[4 + j] = -a[j] * w * w * sin(w * t);
        }
    }
    o->motion = motion[l], o->n_motion = rows, o->t0 = 0.0, o->dt = 1e-3;
}

static int bench(const char *workload, const char *isa_name, int isa, int64_t n, int reps) {
    const double x0[12] = {-M_PI / 2, 0, 0, 0, -M_PI / 2, 0, 0, 0, 0, 0, 0, 0};
    const int64_t cap = n / 100 + 2;
    const int task = strcmp(workload, "dsmc+task") == 0;
    const char *drive = task ? "dsmc" : workload;
    rs = 2024;
    for (int l = 0; l < B; ++l) {
        fj_paper_model(&m[l], drive);
        for (int j = 0; j < 2; ++j) {
            fj_joint *jp = &m[l].plant.joint[j];
            jp->k *= uni(0.9, 1.1), jp->J *= uni(0.9, 1.1), jp->R *= uni(0.9, 1.1), jp->L *= uni(0.9, 1.1);
            jp->lambda0 *= uni(0.9, 1.1);
            m[l].ref[j].kind = FJ_REF_SINE;
            m[l].ref[j].a = 100.0;
            m[l].ref[j].b = 4.0;
        }
        if (task) task_lane(&m[l], l, n);
        fj_data *both[2] = {&d[l], &s[l]};
        for (int k = 0; k < 2; ++k) {
            memset(both[k], 0, sizeof(fj_data));
            both[k]->rec = malloc((size_t)cap * FJ_NREC * 2 * sizeof(double));
            both[k]->rec_capacity = cap;
        }
        if (fj_model_init(&m[l], &d[l]) != FJ_OK) {
            fprintf(stderr, "fj_bench_batch: fj_model_init: %s\n", d[l].err.field);
            return 1;
        }
    }
    fj_model *mp[B];
    fj_data *dp[B];
    for (int l = 0; l < B; ++l) mp[l] = &m[l], dp[l] = &d[l];
    double best_s = INFINITY, best_b = INFINITY;
    for (int r = 0; r < reps; ++r) {
        for (int l = 0; l < B; ++l) {
            fj_data_reset(&m[l], &s[l], x0, 12);
            fj_data_reset(&m[l], &d[l], x0, 12);
        }
        double t0 = cpu_s();
        for (int l = 0; l < B && !batched_only; ++l) fj_step(&m[l], &s[l], n);
        const double ts = cpu_s() - t0;
        fj_error err;
        if (fj_batch_init(&b, mp, dp, B, isa, &err) != FJ_OK) {
            fprintf(stderr, "fj_bench_batch: fj_batch_init: %s\n", err.field);
            return 1;
        }
        t0 = cpu_s();
        fj_batch_step(&b, n);
        const double tb = cpu_s() - t0;
        best_s = ts < best_s ? ts : best_s;
        best_b = tb < best_b ? tb : best_b;
    }
    int same = 1;
    for (int l = 0; l < B; ++l)
        same &= memcmp(d[l].x, s[l].x, sizeof(double) * 16) == 0 && d[l].k == s[l].k &&
                memcmp(&d[l].acc, &s[l].acc, sizeof d[l].acc) == 0 &&
                memcmp(&d[l].outer, &s[l].outer, sizeof d[l].outer) == 0;
    int tripped = 0;
    for (int l = 0; l < B; ++l)
        for (int j = 0; j < 2; ++j) {
            const fj_inverter_state *a = &d[l].inv[j], *c = &s[l].inv[j];
            same &= memcmp(&a->peak_i, &c->peak_i, sizeof a->peak_i) == 0 && a->n_over == c->n_over &&
                    a->tripped == c->tripped && a->trip_k == c->trip_k;
            tripped += c->tripped;
        }
    const double ns_s = best_s / ((double)n * B) * 1e9, ns_b = best_b / ((double)n * B) * 1e9;
    printf("%s %s: scalar %.1f ns/sample, batched %.1f ns/sample per lane, %.2fx%s\n", workload, isa_name, ns_s, ns_b,
           ns_s / ns_b, same ? "" : "  (LANES DIFFER FROM THE SCALAR RUNS)");
    if (task) printf("  (outer loop: %lld updates per lane; over-current protection: %d of %d inverters tripped)\n",
                     (long long)s[0].outer.n_updates, tripped, 2 * B);
    fflush(stdout);
    for (int l = 0; l < B; ++l) free(d[l].rec), free(s[l].rec);
    return same ? 0 : 1;
}

int main(int argc, char **argv) {
    int64_t n = argc > 1 ? (int64_t)atof(argv[1]) : 200000;
    const int reps = argc > 2 ? atoi(argv[2]) : 3;
    const char *only = argc > 3 ? argv[3] : NULL;
    const char *only_isa = argc > 4 ? argv[4] : NULL; /* with it the scalar runs are left out (for a profiler) */
    batched_only = only_isa != NULL;
    if (n < 1 || reps < 1) {
        fprintf(stderr, "usage: fj_bench_batch [n_samples >= 1] [repetitions >= 1] [dsmc|sme|pd|dsmc+task]\n");
        return 2;
    }
    const char *drives[] = {"dsmc", "sme", "pd", "dsmc+task"};
    const struct {
        const char *name;
        int isa;
    } isas[] = {{"avx512", FJ_ISA_AVX512}, {"avx2", FJ_ISA_AVX2}, {"portable", FJ_ISA_PORTABLE}};
    int bad = 0;
    for (int i = 0; i < 4; ++i) {
        if (only && strcmp(only, drives[i]) != 0) continue;
        for (int k = 0; k < 3; ++k) {
            if (!fj_batch_width(isas[k].isa) || (only_isa && strcmp(only_isa, isas[k].name) != 0)) continue;
            if (isas[k].isa != FJ_ISA_PORTABLE && fj_batch_isa_best() < isas[k].isa) continue;
            bad |= bench(drives[i], isas[k].name, isas[k].isa, n, reps);
        }
    }
    return bad;
}
