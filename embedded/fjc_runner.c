/* The vector runner: replays a golden-vector input file (tests/vectors/, docs/embedded.md §3) through one controller
 * of csrc/ctrl/ and writes its outputs. The same source runs on the host (double or float build) and bare metal on
 * QEMU's MPS2 boards (FJC_RUNNER_MCU: file I/O through semihosting, newlib's rdimon; step cost from SysTick under
 * `-icount shift=0`).
 *
 *   fjc_runner IN OUT        (host)
 *   on the MCU the files are fjc_in.bin and fjc_out.bin in QEMU's working directory.
 *
 * Input: header "FJVI", u32 version 1, ctrl (1 pd, 2 dsmc, 3 sme), n_params, n_samples, n_fields; n_params float64
 * (fjc_<ctrl>_params in order, T_s last); rows of n_fields float64 = tau, tau_dot, tau_ddot, i_d, i_q, cos_e,
 * sin_e, tau_d, tau_d_dot, tau_d_ddot. Every value is rounded to fjc_real once, as it is read (float build: (float)).
 * Output: header "FJVO", u32 version 1, n_samples, 9; rows s1, s2, s3, sigma_d, sigma_q, i_q_ref, aux, state0,
 * state1 as float64 (the float build's values widened exactly). State: pd i_q_ref; dsmc sigma_q; sme z, w.
 * stdout: one line "fjc_runner key=value ..." (precision, controller, samples, sizes, ticks of the timed loops). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fjc_dsmc.h"
#include "fjc_pd.h"
#include "fjc_sme.h"

#define NIN 10
#define NOUT 9
#ifndef FJC_RUNNER_MAXN
#define FJC_RUNNER_MAXN 4096 /* samples per vector (the MCU keeps them all in RAM); the host tests raise it */
#endif
#define MAXN FJC_RUNNER_MAXN

#ifdef FJC_SINGLE_PRECISION
#define PRECISION "float"
#else
#define PRECISION "double"
#endif

#include "fjc_systick.h" /* timing (MCU only) */

/* ------------------------------------------------------------------ the controllers behind one signature */
typedef struct {
    int ctrl;
    fjc_pd_params pd_p;
    fjc_pd_coeffs pd_c;
    fjc_pd_state pd_s;
    fjc_dsmc_params dsmc_p;
    fjc_dsmc_coeffs dsmc_c;
    fjc_dsmc_state dsmc_s;
    fjc_sme_params sme_p;
    fjc_sme_coeffs sme_c;
    fjc_sme_state sme_s;
} runner;

static fjc_meas meas[MAXN];
static fjc_out outs[MAXN];
static fjc_real st0[MAXN], st1[MAXN];
static double row[NIN];

static void __attribute__((noinline)) step_pd(runner *r, const fjc_meas *in, fjc_out *o) {
    fjc_pd_step(&r->pd_p, &r->pd_c, &r->pd_s, in, o);
}
static void __attribute__((noinline)) step_dsmc(runner *r, const fjc_meas *in, fjc_out *o) {
    fjc_dsmc_step(&r->dsmc_p, &r->dsmc_c, &r->dsmc_s, in, o);
}
static void __attribute__((noinline)) step_sme(runner *r, const fjc_meas *in, fjc_out *o) {
    fjc_sme_step(&r->sme_p, &r->sme_c, &r->sme_s, in, o);
}
/* the timing baseline: the same call with no work */
static void __attribute__((noinline)) step_none(runner *r, const fjc_meas *in, fjc_out *o) {
    (void)r, (void)in, (void)o;
    __asm volatile("" ::: "memory");
}
typedef void (*step_fn)(runner *, const fjc_meas *, fjc_out *);

static int die(const char *what) {
    printf("fjc_runner error=%s\n", what);
    return 1;
}
static uint32_t rd_u32(const unsigned char *b) {
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

static int init(runner *r, const double *p, uint32_t np) {
    switch (r->ctrl) {
    case 1:
        if (np != 4) return 1;
        r->pd_p.k_p = (fjc_real)p[0], r->pd_p.k_d = (fjc_real)p[1], r->pd_p.i_max = (fjc_real)p[2];
        r->pd_p.T_s = (fjc_real)p[3];
        if (fjc_pd_init(&r->pd_p, &r->pd_c) != FJC_OK) return 1;
        fjc_pd_reset(&r->pd_s);
        return 0;
    case 2:
        if (np != 4) return 1;
        r->dsmc_p.c0 = (fjc_real)p[0], r->dsmc_p.c1 = (fjc_real)p[1], r->dsmc_p.kappa = (fjc_real)p[2];
        r->dsmc_p.T_s = (fjc_real)p[3];
        if (fjc_dsmc_init(&r->dsmc_p, &r->dsmc_c) != FJC_OK) return 1;
        fjc_dsmc_reset(&r->dsmc_s);
        return 0;
    case 3:
        if (np != 9) return 1;
        r->sme_p.c0 = (fjc_real)p[0], r->sme_p.c1 = (fjc_real)p[1], r->sme_p.M_s = (fjc_real)p[2];
        r->sme_p.mu = (fjc_real)p[3], r->sme_p.i_max = (fjc_real)p[4], r->sme_p.k_t = (fjc_real)p[5];
        r->sme_p.a_hat = (fjc_real)p[6], r->sme_p.b_hat = (fjc_real)p[7], r->sme_p.T_s = (fjc_real)p[8];
        return fjc_sme_init(&r->sme_p, &r->sme_c) != FJC_OK;
    default:
        return 1;
    }
}

static void state_of(const runner *r, fjc_real *a, fjc_real *b) {
    *a = *b = (fjc_real)0;
    if (r->ctrl == 1) *a = r->pd_s.i_q_ref;
    if (r->ctrl == 2) *a = r->dsmc_s.sigma_q;
#ifdef FJC_SINGLE_PRECISION
    if (r->ctrl == 3) *a = r->sme_s.z + r->sme_s.tau_dot_prev, *b = r->sme_s.w; /* z = d + tau_dot_prev */
#else
    if (r->ctrl == 3) *a = r->sme_s.z, *b = r->sme_s.w;
#endif
}

/* time n calls of f over the stored measurements (controller state is reset again afterwards by the caller) */
static uint32_t timed(step_fn f, runner *r, uint32_t n) {
    const uint32_t a = tick_now();
    for (uint32_t k = 0; k < n; ++k) f(r, &meas[k], &outs[k]);
    return tick_diff(a, tick_now());
}

int main(int argc, char **argv) {
#ifdef FJC_RUNNER_MCU
    const char *in_path = "fjc_in.bin", *out_path = "fjc_out.bin";
    (void)argc, (void)argv;
#else
    if (argc != 3) return die("usage:fjc_runner_IN_OUT");
    const char *in_path = argv[1], *out_path = argv[2];
#endif
    static runner r;
    unsigned char head[24];
    FILE *f = fopen(in_path, "rb");
    if (!f) return die("open_input");
    if (fread(head, 1, 24, f) != 24 || memcmp(head, "FJVI", 4) != 0 || rd_u32(head + 4) != 1) return die("header");
    r.ctrl = (int)rd_u32(head + 8);
    const uint32_t np = rd_u32(head + 12), n = rd_u32(head + 16), nf = rd_u32(head + 20);
    if (np > 16 || nf != NIN || n < 1 || n > MAXN) return die("sizes");
    double p[16];
    if (fread(p, sizeof(double), np, f) != np) return die("params");
    if (init(&r, p, np)) return die("init");
    for (uint32_t k = 0; k < n; ++k) {
        if (fread(row, sizeof(double), NIN, f) != NIN) return die("rows");
        fjc_meas *m = &meas[k];
        m->tau = (fjc_real)row[0], m->tau_dot = (fjc_real)row[1], m->tau_ddot = (fjc_real)row[2];
        m->i_d = (fjc_real)row[3], m->i_q = (fjc_real)row[4];
        m->theta_e = (fjc_real)0, m->cos_e = (fjc_real)row[5], m->sin_e = (fjc_real)row[6];
        m->ref.tau_d = (fjc_real)row[7], m->ref.tau_d_dot = (fjc_real)row[8], m->ref.tau_d_ddot = (fjc_real)row[9];
        m->ref.tau_d_dddot = (fjc_real)0;
    }
    fclose(f);
    if (r.ctrl == 3) fjc_sme_reset(&r.sme_s, &meas[0]);
    const step_fn step = r.ctrl == 1 ? step_pd : r.ctrl == 2 ? step_dsmc : step_sme;
    /* the replay whose outputs are written */
    for (uint32_t k = 0; k < n; ++k) {
        step(&r, &meas[k], &outs[k]);
        state_of(&r, &st0[k], &st1[k]);
    }
    f = fopen(out_path, "wb");
    if (!f) return die("open_output");
    unsigned char oh[16] = {'F', 'J', 'V', 'O', 1, 0, 0, 0, 0, 0, 0, 0, NOUT, 0, 0, 0};
    for (int i = 0; i < 4; ++i) oh[8 + i] = (unsigned char)(n >> (8 * i));
    fwrite(oh, 1, 16, f);
    for (uint32_t k = 0; k < n; ++k) {
        const fjc_out *o = &outs[k];
        const double v[NOUT] = {o->s[0], o->s[1], o->s[2], o->sigma_d, o->sigma_q, o->i_q_ref, o->aux, st0[k], st1[k]};
        if (fwrite(v, sizeof(double), NOUT, f) != NOUT) return die("write");
    }
    fclose(f);
    /* timing: the replay again (state reset), the baseline, and the calibration loop */
    tick_start();
    if (init(&r, p, np)) return die("init");
    if (r.ctrl == 3) fjc_sme_reset(&r.sme_s, &meas[0]);
    const uint32_t t_step = timed(step, &r, n);
    const uint32_t t_none = timed(step_none, &r, n);
    const uint32_t cal_n = 100000u;
    const uint32_t a = tick_now();
    known_loop(cal_n);
    const uint32_t t_cal = tick_diff(a, tick_now());
    size_t ram = r.ctrl == 1   ? sizeof r.pd_p + sizeof r.pd_c + sizeof r.pd_s
                 : r.ctrl == 2 ? sizeof r.dsmc_p + sizeof r.dsmc_c + sizeof r.dsmc_s
                               : sizeof r.sme_p + sizeof r.sme_c + sizeof r.sme_s;
    printf("fjc_runner precision=%s ctrl=%d n=%lu state_bytes=%lu meas_bytes=%lu out_bytes=%lu ticks_step=%lu "
           "ticks_empty=%lu ticks_cal=%lu cal_instr=%lu\n",
           PRECISION, r.ctrl, (unsigned long)n, (unsigned long)ram, (unsigned long)sizeof(fjc_meas),
           (unsigned long)sizeof(fjc_out), (unsigned long)t_step, (unsigned long)t_none, (unsigned long)t_cal,
           (unsigned long)(2u * cal_n + 1u));
    return 0;
}
