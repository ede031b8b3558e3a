/* Standalone benchmark of the flexjoint engine (no Python): the paper's robot (2 joints, RK4, switched inverter,
 * closed loop) on case (c) of the study (tau_d = 100 sin(2 pi 4 t) N m on both joints), k = 10 000 N m/rad,
 * U0 = 120 V, T_s = 1 us, one RK4 step per sample, recording one row every 100 samples (10 kHz) into a buffer.
 *
 *   usage: fj_bench [n_steps = 2e6] [repetitions = 5] [dsmc|sme] [generic]
 *
 * (a fourth argument `generic` runs the n-joint engine path instead of the planar fast path, for comparison)
 *
 * For each controller (DSMC, SME) it runs n_steps samples `repetitions` times from the same initial state (each
 * repetition resets the data) and prints the best repetition as exactly one line per controller:
 *
 *   dsmc: 231.4 ns/step, 4.32e6 steps/s
 *
 * (tooling parses this format). The PWM drives (docs/drives.md) follow: `foc` (FOC with the PD outer loop on a 20 kHz
 * carrier, exact switching instants, T_s = 1 us) and `foc_avg` (the same drive averaged, the engine at T_s = 25 us =
 * the update period), each with its time per simulated microsecond:
 *
 *   foc_avg: 412.0 ns/step, 2.43e6 steps/s, 16.5 ns per simulated us
 *
 * (n_steps is then the number of samples at T_s = 1 us; foc_avg runs n_steps / 25 samples of 25 us). Time is wall time (CLOCK_MONOTONIC) around fj_step only, model building excluded;
 * the best thread CPU time (CLOCK_THREAD_CPUTIME_ID, insensitive to other load on a shared machine) goes to stderr
 * with a checksum of the final state. */
#define _POSIX_C_SOURCE 199309L
#include "fj.h"
#include "fj_paper_model.h"
#include "fj_drive_foc.h"
#include "fjc_pwm.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static double clock_s(clockid_t id) {
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The paper's plant (tests/c/fj_paper_model.h) with case (c)'s reference, 100 sin(2 pi 4 t) N m. */
static void paper_model(fj_model *m, const char *ctrl) {
    const int foc = strncmp(ctrl, "foc", 3) == 0;
    fj_paper_model(m, foc ? "pd" : ctrl);
    if (foc) {
        /* FOC, PD outer loop (the paper's gains), 20 kHz carrier, two updates per period, 1 kHz bandwidth */
        const int avg = strcmp(ctrl, "foc_avg") == 0;
        if (avg) m->T_s = 25e-6;
        for (int j = 0; j < 2; ++j) {
            fjc_pd_params pd;
            memcpy(&pd, &m->drive[j].p, sizeof pd);
            fj_foc_drive_params *f = (fj_foc_drive_params *)&m->drive[j].p;
            memset(f, 0, sizeof *f);
            m->drive[j].kind = fj_drive_find("foc");
            fj_inverter *inv = &m->plant.inverter[j];
            inv->kind = avg ? FJ_INV_PWM_AVERAGED : FJ_INV_PWM;
            inv->f_pwm = 20000.0;
            inv->updates = 2;
            f->modulation = FJC_MOD_SVPWM;
            f->outer = FJ_FOC_OUTER_PD;
            f->pd = pd;
            f->foc.R = m->plant.joint[j].R;
            f->foc.L = m->plant.joint[j].L;
            f->foc.lambda0 = m->plant.joint[j].lambda0;
            f->foc.bandwidth = 2000.0 * M_PI;
        }
    }
    for (int j = 0; j < 2; ++j) {
        m->ref[j].kind = FJ_REF_SINE;
        m->ref[j].a = 100.0;
        m->ref[j].b = 4.0;
    }
}

/* "4.32e6": three significant digits, exponent without sign padding. */
static void fmt_rate(char *buf, size_t n, double v) {
    int e = (int)floor(log10(v));
    double mant = v / pow(10.0, e);
    if (mant >= 9.995) { mant /= 10.0; e += 1; }
    snprintf(buf, n, "%.2fe%d", mant, e);
}

static int generic_path = 0;

static int bench(const char *name, int64_t n_steps, int reps) {
    static fj_model m;
    static fj_data d;
    paper_model(&m, name);
    m.path = generic_path ? FJ_PATH_GENERIC : FJ_PATH_AUTO;
    const int64_t cap = n_steps / m.record_every + 1;
    double *rec = malloc((size_t)cap * FJ_NREC * 2 * sizeof(double));
    if (!rec) { fprintf(stderr, "fj_bench: out of memory\n"); return 1; }
    memset(&d, 0, sizeof d);
    d.rec = rec;
    d.rec_capacity = cap;
    if (fj_model_init(&m, &d) != FJ_OK) {
        fprintf(stderr, "fj_bench: fj_model_init failed on %s = %g\n", d.err.field, d.err.value);
        return 1;
    }
    const double x0[12] = {-M_PI / 2, 0, 0, 0, -M_PI / 2, 0, 0, 0, 0, 0, 0, 0};
    double best = INFINITY, best_cpu = INFINITY, checksum = 0.0;
    for (int r = 0; r < reps; ++r) {
        d.rec = rec;
        d.rec_capacity = cap;
        if (fj_data_reset(&m, &d, x0, 12) != FJ_OK) { fprintf(stderr, "fj_bench: reset failed\n"); return 1; }
        const double t0 = clock_s(CLOCK_MONOTONIC), c0 = clock_s(CLOCK_THREAD_CPUTIME_ID);
        const fj_status st = fj_step(&m, &d, n_steps);
        const double dt = clock_s(CLOCK_MONOTONIC) - t0, dc = clock_s(CLOCK_THREAD_CPUTIME_ID) - c0;
        if (st != FJ_OK) { fprintf(stderr, "fj_bench: %s run failed with status %d\n", name, st); return 1; }
        if (dt < best) best = dt;
        if (dc < best_cpu) best_cpu = dc;
        checksum = d.x[0] + d.x[1] + d.acc[0].sum_e2 + (double)d.rec_count;
    }
    const double ns = best / (double)n_steps * 1e9;
    char rate[32];
    fmt_rate(rate, sizeof rate, (double)n_steps / best);
    if (strncmp(name, "foc", 3) == 0)
        printf("%s: %.1f ns/step, %s steps/s, %.2f ns per simulated us\n", name, ns, rate, ns / (m.T_s * 1e6));
    else
        printf("%s: %.1f ns/step, %s steps/s\n", name, ns, rate);
    fflush(stdout);
    /* keep the result observable; goes to stderr so the stdout format stays one line per controller */
    fprintf(stderr, "fj_bench: %s %lld steps x %d reps, %lld records, best thread CPU time %.1f ns/step, "
            "checksum %.17g\n", name, (long long)n_steps, reps, (long long)d.rec_count,
            best_cpu / (double)n_steps * 1e9, checksum);
    free(rec);
    return 0;
}

int main(int argc, char **argv) {
    int64_t n_steps = 2000000;
    int reps = 5;
    if (argc > 1) {
        char *end;
        double v = strtod(argv[1], &end);
        if (*end != '\0' || !(v >= 1.0) || !(v <= 1e11)) {
            fprintf(stderr, "fj_bench: n_steps = '%s': must be a number between 1 and 1e11\n", argv[1]);
            return 2;
        }
        n_steps = (int64_t)v;
    }
    if (argc > 2) {
        reps = atoi(argv[2]);
        if (reps < 1 || reps > 1000) {
            fprintf(stderr, "fj_bench: repetitions = '%s': must be an integer between 1 and 1000\n", argv[2]);
            return 2;
        }
    }
    /* optional third argument: one controller only (for instruction counts per controller) */
    const char *only = argc > 3 ? argv[3] : NULL;
    generic_path = argc > 4 && strcmp(argv[4], "generic") == 0;
    const char *names[] = {"dsmc", "sme", "foc", "foc_avg"};
    for (int i = 0; i < 4; ++i)
        if (!only || strcmp(only, names[i]) == 0)
            if (bench(names[i], i == 3 ? (n_steps + 24) / 25 : n_steps, reps)) return 1;
    return 0;
}
