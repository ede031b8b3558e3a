/* The bridge between the double-precision engine (fj_drives.c) and the single-precision controllers
 * (fj_drives_f32.c, compiled with -DFJC_SINGLE_PRECISION, which calls the fjcf_* build of csrc/ctrl/). Internal.
 * Only fixed-width types cross it: the two sides see different fjc_real, so neither may pass an fjc_* struct.
 *
 * The float controller's params and coeffs live in fj_drive_coeffs.f32, its state in fj_drive_state.f32 (arrays of
 * float, sizes FJ_F32_COEFFS / FJ_F32_STATE of fj.h; fj_drives_f32.c checks at compile time that they fit). The
 * measurement crosses as FJF_NIN floats in the order below, rounded from the engine's doubles (what an MCU reading
 * double-precision vectors or a float ADC pipeline sees); the outputs as the three switch states and four floats. */
#ifndef FJ_DRIVES_F32_H
#define FJ_DRIVES_F32_H
#include <stdint.h>

enum {
    FJF_TAU = 0, FJF_TAU_DOT, FJF_TAU_DDOT, FJF_I_D, FJF_I_Q, FJF_THETA_E, FJF_COS_E, FJF_SIN_E,
    FJF_TAU_D, FJF_TAU_D_DOT, FJF_TAU_D_DDOT, FJF_TAU_D_DDDOT,
    FJF_NIN
};
/* outputs besides s[3]: sigma_d, sigma_q, i_q_ref, aux (the fields of fjc_out, in order) */
enum { FJF_SIGMA_D = 0, FJF_SIGMA_Q, FJF_I_Q_REF, FJF_AUX, FJF_NOUT };

/* init: the double params (the fields of fjc_<name>_params in order, T_s last) rounded to float, validated by
 * fjcf_<name>_init; returns 0 on success, 1 (FJC_EARG) otherwise. */
int fjf_pd_init(const double p[4], float *cs);
void fjf_pd_reset(float *ss);
void fjf_pd_step(const float *cs, float *ss, const float in[FJF_NIN], int8_t s[3], float o[FJF_NOUT]);

int fjf_dsmc_init(const double p[4], float *cs);
void fjf_dsmc_reset(float *ss);
void fjf_dsmc_step(const float *cs, float *ss, const float in[FJF_NIN], int8_t s[3], float o[FJF_NOUT]);

int fjf_sme_init(const double p[9], float *cs);
void fjf_sme_reset(float *ss, const float in0[FJF_NIN]);
void fjf_sme_step(const float *cs, float *ss, const float in[FJF_NIN], int8_t s[3], float o[FJF_NOUT]);

#endif
