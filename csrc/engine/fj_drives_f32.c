/* The single-precision drive kinds (pd_f32, dsmc_f32, sme_f32): the bridge of fj_drives_f32.h. This file is
 * compiled with -DFJC_SINGLE_PRECISION (CMake target fj_engine_f32), so fjc_real is float and the controller calls
 * link to the fjcf_* objects of csrc/ctrl/ built the same way: the code an MCU runs (docs/embedded.md). It must not
 * include fj.h, whose structs would change layout under FJC_SINGLE_PRECISION. */
#ifndef FJC_SINGLE_PRECISION
#error "fj_drives_f32.c is the single-precision bridge: compile it with -DFJC_SINGLE_PRECISION"
#endif
#include "fj_drives_f32.h"
#include "fjc_dsmc.h"
#include "fjc_pd.h"
#include "fjc_sme.h"
#ifdef FJ_H
#error "fj_drives_f32.c must not see fj.h"
#endif

/* the storage the double side reserves (fj.h: FJ_F32_COEFFS, FJ_F32_STATE floats); checked below */
#define F32_COEFFS 16
#define F32_STATE 4
/* the structs hold floats only, so float alignment suffices; a struct that outgrows its storage fails to compile */
#define FITS(T, n) typedef char fits_##T[(sizeof(T) <= (n) * sizeof(float)) ? 1 : -1]

typedef struct { fjc_pd_params p; fjc_pd_coeffs c; } pd_f32;
typedef struct { fjc_dsmc_params p; fjc_dsmc_coeffs c; } dsmc_f32;
typedef struct { fjc_sme_params p; fjc_sme_coeffs c; } sme_f32;
FITS(pd_f32, F32_COEFFS);
FITS(dsmc_f32, F32_COEFFS);
FITS(sme_f32, F32_COEFFS);
FITS(fjc_pd_state, F32_STATE);
FITS(fjc_dsmc_state, F32_STATE);
FITS(fjc_sme_state, F32_STATE);

static void meas_of(const float in[FJF_NIN], fjc_meas *m) {
    m->tau = in[FJF_TAU];
    m->tau_dot = in[FJF_TAU_DOT];
    m->tau_ddot = in[FJF_TAU_DDOT];
    m->i_d = in[FJF_I_D];
    m->i_q = in[FJF_I_Q];
    m->theta_e = in[FJF_THETA_E];
    m->cos_e = in[FJF_COS_E];
    m->sin_e = in[FJF_SIN_E];
    m->ref.tau_d = in[FJF_TAU_D];
    m->ref.tau_d_dot = in[FJF_TAU_D_DOT];
    m->ref.tau_d_ddot = in[FJF_TAU_D_DDOT];
    m->ref.tau_d_dddot = in[FJF_TAU_D_DDDOT];
}
static void out_of(const fjc_out *r, int8_t s[3], float o[FJF_NOUT]) {
    s[0] = r->s[0];
    s[1] = r->s[1];
    s[2] = r->s[2];
    o[FJF_SIGMA_D] = r->sigma_d;
    o[FJF_SIGMA_Q] = r->sigma_q;
    o[FJF_I_Q_REF] = r->i_q_ref;
    o[FJF_AUX] = r->aux;
}

/* ------------------------------------------------------------------ PD */
int fjf_pd_init(const double p[4], float *cs) {
    pd_f32 *b = (pd_f32 *)(void *)cs;
    b->p.k_p = (float)p[0];
    b->p.k_d = (float)p[1];
    b->p.i_max = (float)p[2];
    b->p.T_s = (float)p[3];
    return fjc_pd_init(&b->p, &b->c) == FJC_OK ? 0 : 1;
}
void fjf_pd_reset(float *ss) { fjc_pd_reset((fjc_pd_state *)(void *)ss); }
void fjf_pd_step(const float *cs, float *ss, const float in[FJF_NIN], int8_t s[3], float o[FJF_NOUT]) {
    const pd_f32 *b = (const pd_f32 *)(const void *)cs;
    fjc_meas m;
    fjc_out r;
    meas_of(in, &m);
    fjc_pd_step(&b->p, &b->c, (fjc_pd_state *)(void *)ss, &m, &r);
    out_of(&r, s, o);
}

/* ------------------------------------------------------------------ DSMC */
int fjf_dsmc_init(const double p[4], float *cs) {
    dsmc_f32 *b = (dsmc_f32 *)(void *)cs;
    b->p.c0 = (float)p[0];
    b->p.c1 = (float)p[1];
    b->p.kappa = (float)p[2];
    b->p.T_s = (float)p[3];
    return fjc_dsmc_init(&b->p, &b->c) == FJC_OK ? 0 : 1;
}
void fjf_dsmc_reset(float *ss) { fjc_dsmc_reset((fjc_dsmc_state *)(void *)ss); }
void fjf_dsmc_step(const float *cs, float *ss, const float in[FJF_NIN], int8_t s[3], float o[FJF_NOUT]) {
    const dsmc_f32 *b = (const dsmc_f32 *)(const void *)cs;
    fjc_meas m;
    fjc_out r;
    meas_of(in, &m);
    fjc_dsmc_step(&b->p, &b->c, (fjc_dsmc_state *)(void *)ss, &m, &r);
    out_of(&r, s, o);
}

/* ------------------------------------------------------------------ SME */
int fjf_sme_init(const double p[9], float *cs) {
    sme_f32 *b = (sme_f32 *)(void *)cs;
    b->p.c0 = (float)p[0];
    b->p.c1 = (float)p[1];
    b->p.M_s = (float)p[2];
    b->p.mu = (float)p[3];
    b->p.i_max = (float)p[4];
    b->p.k_t = (float)p[5];
    b->p.a_hat = (float)p[6];
    b->p.b_hat = (float)p[7];
    b->p.T_s = (float)p[8];
    return fjc_sme_init(&b->p, &b->c) == FJC_OK ? 0 : 1;
}
void fjf_sme_reset(float *ss, const float in0[FJF_NIN]) {
    fjc_meas m;
    meas_of(in0, &m);
    fjc_sme_reset((fjc_sme_state *)(void *)ss, &m);
}
void fjf_sme_step(const float *cs, float *ss, const float in[FJF_NIN], int8_t s[3], float o[FJF_NOUT]) {
    const sme_f32 *b = (const sme_f32 *)(const void *)cs;
    fjc_meas m;
    fjc_out r;
    meas_of(in, &m);
    fjc_sme_step(&b->p, &b->c, (fjc_sme_state *)(void *)ss, &m, &r);
    out_of(&r, s, o);
}
