/* The vector runner of a user controller (csrc/ctrl/fjc_user.h; `flexjoint embedded --controller FILE`,
 * docs/your-controller.md §7): replays a golden-vector input through the controller and writes what it produced.
 * Not compiled alone: flexjoint.studies.mcu writes one translation unit of the controller's file, then
 * `#define FJC_USER_NAME <name>` and `#include "fjc_user_runner.c"`. The same source runs on the host (double or
 * float build) and bare metal on QEMU's MPS2 boards (FJC_RUNNER_MCU: files through semihosting, the step's cost from
 * SysTick under `-icount shift=0`, fjc_systick.h).
 *
 *   runner IN OUT            (host)
 *   on the MCU the files are fjc_in.bin and fjc_out.bin in QEMU's working directory.
 *
 * Input: "FJUI", u32 version 1, n_params, n_samples, n_fields (12); FJ_USER_NENV = 13 float64 (the env of init, the
 * fields of fjc_user_env in order); n_params float64 (the params struct, fields in order, arrays flattened); rows of
 * 12 float64 (the fields of fjc_meas in order: what the drive saw at each of its steps). Every value is rounded to
 * fjc_real once, as it is read.
 * Output: "FJUO", u32 version 1, n_samples, 13, state_bytes; per step 13 float64 (s1, s2, s3, clipped, u_d, u_q,
 * duty1..3, sigma_d, sigma_q, i_q_ref, aux: the fjc_user_out of the step, the float build's values widened exactly),
 * then the state struct's state_bytes bytes, padded with zeros to a multiple of 8.
 * stdout: one line "fjc_runner key=value ..." (precision, samples, sizes, ticks of the timed loops). */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fjc_systick.h"
#include "fjc_user.h"

#define FJC_UR_CAT_(a, b) a##b
#define FJC_UR_CAT(a, b) FJC_UR_CAT_(a, b)
#define UR_PARAMS FJC_UR_CAT(FJC_USER_NAME, _params)
#define UR_COEFFS FJC_UR_CAT(FJC_USER_NAME, _coeffs)
#define UR_STATE FJC_UR_CAT(FJC_USER_NAME, _state)
#define UR_INIT FJC_UR_CAT(FJC_USER_NAME, _init)
#define UR_RESET FJC_UR_CAT(FJC_USER_NAME, _reset)
#define UR_STEP FJC_UR_CAT(FJC_USER_NAME, _step)

#define UR_NIN 12
#define UR_NOUT 13
#define UR_NENV 13
#ifndef FJC_RUNNER_MAXN
#define FJC_RUNNER_MAXN 4096 /* steps per vector (the MCU keeps the measurements in RAM) */
#endif
#ifdef FJC_SINGLE_PRECISION
#define UR_PRECISION "float"
#else
#define UR_PRECISION "double"
#endif

/* the params struct holds fjc_real fields only, so it is an array of fjc_real (flexjoint checks it) */
typedef char ur_params_are_fjc_real[(sizeof(UR_PARAMS) % sizeof(fjc_real) == 0) ? 1 : -1];
typedef char ur_env_is_fjc_real[(sizeof(fjc_user_env) == UR_NENV * sizeof(fjc_real)) ? 1 : -1];
typedef char ur_meas_is_fjc_real[(sizeof(fjc_meas) == UR_NIN * sizeof(fjc_real)) ? 1 : -1];

static fjc_meas ur_meas[FJC_RUNNER_MAXN];
static UR_PARAMS ur_p;
static UR_COEFFS ur_c;
static UR_STATE ur_s;
static fjc_user_env ur_env;
static fjc_user_out ur_out;

static int ur_die(const char *what) {
    printf("fjc_runner error=%s\n", what);
    return 1;
}
static uint32_t ur_u32(const unsigned char *b) {
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}
/* n values of fjc_real from float64 in the file */
static int ur_read(FILE *f, fjc_real *dst, uint32_t n) {
    double v;
    for (uint32_t i = 0; i < n; ++i) {
        if (fread(&v, sizeof v, 1, f) != 1) return 1;
        dst[i] = (fjc_real)v;
    }
    return 0;
}

static void __attribute__((noinline)) ur_step(const fjc_meas *in, fjc_user_out *o) {
    memset(o, 0, sizeof *o);
    UR_STEP(&ur_p, &ur_c, &ur_s, in, o);
}
/* the timing baseline: the same call and clearing with no work */
static void __attribute__((noinline)) ur_step_none(const fjc_meas *in, fjc_user_out *o) {
    (void)in;
    memset(o, 0, sizeof *o);
    __asm volatile("" ::: "memory");
}
typedef void (*ur_step_fn)(const fjc_meas *, fjc_user_out *);
static uint32_t ur_timed(ur_step_fn f, uint32_t n) {
    const uint32_t a = tick_now();
    for (uint32_t k = 0; k < n; ++k) f(&ur_meas[k], &ur_out);
    return tick_diff(a, tick_now());
}

int main(int argc, char **argv) {
#ifdef FJC_RUNNER_MCU
    const char *in_path = "fjc_in.bin", *out_path = "fjc_out.bin";
    (void)argc, (void)argv;
#else
    if (argc != 3) return ur_die("usage:runner_IN_OUT");
    const char *in_path = argv[1], *out_path = argv[2];
#endif
    unsigned char head[20];
    FILE *f = fopen(in_path, "rb");
    if (!f) return ur_die("open_input");
    if (fread(head, 1, 20, f) != 20 || memcmp(head, "FJUI", 4) != 0 || ur_u32(head + 4) != 1) return ur_die("header");
    const uint32_t np = ur_u32(head + 8), n = ur_u32(head + 12), nf = ur_u32(head + 16);
    if (np * sizeof(fjc_real) != sizeof ur_p || nf != UR_NIN || n < 1 || n > FJC_RUNNER_MAXN) return ur_die("sizes");
    if (ur_read(f, (fjc_real *)(void *)&ur_env, UR_NENV)) return ur_die("env");
    if (ur_read(f, (fjc_real *)(void *)&ur_p, np)) return ur_die("params");
    for (uint32_t k = 0; k < n; ++k)
        if (ur_read(f, (fjc_real *)(void *)&ur_meas[k], UR_NIN)) return ur_die("rows");
    fclose(f);
    if (UR_INIT(&ur_p, &ur_c, &ur_env) != FJC_OK) return ur_die("init");
    UR_RESET(&ur_p, &ur_c, &ur_s, &ur_meas[0]);
    /* the replay whose outputs are written */
    f = fopen(out_path, "wb");
    if (!f) return ur_die("open_output");
    const uint32_t sb = (uint32_t)sizeof ur_s, pad = (8u - sb % 8u) % 8u;
    unsigned char oh[20] = {'F', 'J', 'U', 'O', 1, 0, 0, 0};
    for (int i = 0; i < 4; ++i) {
        oh[8 + i] = (unsigned char)(n >> (8 * i));
        oh[12 + i] = (unsigned char)((uint32_t)UR_NOUT >> (8 * i));
        oh[16 + i] = (unsigned char)(sb >> (8 * i));
    }
    if (fwrite(oh, 1, 20, f) != 20) return ur_die("write");
    static const unsigned char zeros[8] = {0};
    for (uint32_t k = 0; k < n; ++k) {
        ur_step(&ur_meas[k], &ur_out);
        const fjc_user_out *o = &ur_out;
        const double v[UR_NOUT] = {o->s[0],   o->s[1],   o->s[2],   o->clipped, o->u_d,     o->u_q,  o->duty[0],
                                   o->duty[1], o->duty[2], o->sigma_d, o->sigma_q, o->i_q_ref, o->aux};
        if (fwrite(v, sizeof(double), UR_NOUT, f) != UR_NOUT || fwrite(&ur_s, 1, sb, f) != sb ||
            fwrite(zeros, 1, pad, f) != pad)
            return ur_die("write");
    }
    fclose(f);
    /* timing: the replay again (state reset), the baseline, and the calibration loop */
    tick_start();
    if (UR_INIT(&ur_p, &ur_c, &ur_env) != FJC_OK) return ur_die("init");
    UR_RESET(&ur_p, &ur_c, &ur_s, &ur_meas[0]);
    const uint32_t t_step = ur_timed(ur_step, n);
    const uint32_t t_none = ur_timed(ur_step_none, n);
    const uint32_t cal_n = 100000u;
    const uint32_t a = tick_now();
    known_loop(cal_n);
    const uint32_t t_cal = tick_diff(a, tick_now());
    printf("fjc_runner precision=%s n=%lu params_bytes=%lu coeffs_bytes=%lu state_bytes=%lu ticks_step=%lu "
           "ticks_empty=%lu ticks_cal=%lu cal_instr=%lu\n",
           UR_PRECISION, (unsigned long)n, (unsigned long)sizeof ur_p, (unsigned long)sizeof ur_c,
           (unsigned long)sizeof ur_s, (unsigned long)t_step, (unsigned long)t_none, (unsigned long)t_cal,
           (unsigned long)(2u * cal_n + 1u));
    return 0;
}
