/* The link names of the single-precision build (internal; included by fjc.h under FJC_SINGLE_PRECISION only, so
 * the Python loader never reads it). Every external function of the controller library is renamed fjcf_*, so the
 * float and the double objects of the same sources link into one library (the simulator runs both: drive kinds
 * `pd` and `pd_f32`, ...). A program built for an MCU with -DFJC_SINGLE_PRECISION keeps writing fjc_pd_step etc.;
 * the linker sees fjcf_pd_step. Types need no renaming: no translation unit sees both precisions.
 * A new controller source compiled in float adds its external functions here (tests/test_embedded.py checks that
 * the float objects define no fjc_* symbol). */
#ifndef FJC_F32_NAMES_H
#define FJC_F32_NAMES_H

#define fjc_switching_law fjcf_switching_law
#define fjc_pd_init fjcf_pd_init
#define fjc_pd_reset fjcf_pd_reset
#define fjc_pd_step fjcf_pd_step
#define fjc_dsmc_init fjcf_dsmc_init
#define fjc_dsmc_reset fjcf_dsmc_reset
#define fjc_dsmc_step fjcf_dsmc_step
#define fjc_sme_init fjcf_sme_init
#define fjc_sme_reset fjcf_sme_reset
#define fjc_sme_step fjcf_sme_step
#define fjc_diff_init fjcf_diff_init
#define fjc_diff_reset fjcf_diff_reset
#define fjc_diff_step fjcf_diff_step

#endif
