/* Drive kind "dsmc" (and its single-precision twin "dsmc_f32"): direct sliding-mode control of the inverter
 * switches (docs/controllers.md §3; the law is csrc/ctrl/fjc_dsmc.c). */
#include "fj_drive_impl.h"
#include "fjc_dsmc.h"

#if defined(FJ_LANES)
/* ------------------------------------------------------------------ the lanes (docs/batch.md §4): the law's
 * template on the lane images of its structs, in every lane the bits of the scalar step */
#include "fj_lanes_model_impl.h"
typedef struct {
    fj_vd c0, c1, kappa, T_s;
} fjc_dsmc_params_lanes;
typedef struct {
    fj_vd c0, c1, kappa;
} fjc_dsmc_coeffs_lanes;
typedef struct {
    fj_vd sigma_q;
} fjc_dsmc_state_lanes;
FJ_LANES_AT(fjc_dsmc_params, kappa);
FJ_LANES_AT(fjc_dsmc_params, T_s);
FJ_LANES_SIZE(fjc_dsmc_params);
FJ_LANES_AT(fjc_dsmc_coeffs, kappa);
FJ_LANES_SIZE(fjc_dsmc_coeffs);
FJ_LANES_SIZE(fjc_dsmc_state);
#include "fj_lanes_inst_impl.h"
#include "fjc_dsmc_tpl_impl.h"

static void lanes_step(const void *p, const void *c, void *s, fj_vd t, const fjc_meas_lanes *in, fjc_out_lanes *out,
                       fj_cmd_lanes *cmd) {
    (void)p, (void)t, (void)cmd;
    fjc_dsmc_law_lanes(c, s, in, out);
}
FJ_DRIVE_LANES(dsmc) = {"dsmc", lanes_step};
#elif !defined(FJC_SINGLE_PRECISION)
FJ_DRIVE_FITS(fjc_dsmc_coeffs, fj_drive_coeffs);
FJ_DRIVE_FITS(fjc_dsmc_state, fj_drive_state);

static fj_status init(void *params, void *coeffs, const fj_drive_env *env, double *band_d, double *band_q,
                      fj_error *err) {
    fjc_dsmc_params *p = params;
    p->T_s = env->T_u;
    if (fjc_dsmc_init(p, coeffs) != FJC_OK) {
        const fj_param_ref ps[] = {{"c0", p->c0, 0}, {"c1", p->c1, 0}, {"kappa", p->kappa, 0}, {"T_s", p->T_s, 0}};
        return fj_drive_bad(err, env->j, "dsmc", ps, 4);
    }
    /* s_d = kappa i_d: b = kappa / L; s_tau: b = k gamma k_t / (J L) */
    const fj_joint *jp = env->joint;
    *band_d = fj_drive_umax2(env) * p->kappa / jp->L;
    *band_q = fj_drive_umax2(env) * jp->k * jp->gamma * env->k_t / (jp->J * jp->L);
    return FJ_OK;
}
static void reset(const void *p, const void *c, void *s, const fjc_meas *in0, fj_cmd *cmd) {
    (void)p, (void)c, (void)in0, (void)cmd;
    fjc_dsmc_reset(s);
}
static void step(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out, fj_cmd *cmd) {
    (void)t, (void)cmd;
    fjc_dsmc_step(p, c, s, in, out);
}
FJ_DRIVE(dsmc) = {"dsmc", FJ_OUT_SWITCH, 1, 1, "fjc_dsmc_params", "dsmc_f32", init, reset, step};

FJ_DRIVE_F32(dsmc, init, "c0", "c1", "kappa", "T_s") = {"dsmc_f32", FJ_OUT_SWITCH, 1, 1, "fjc_dsmc_params", NULL,
                                                        dsmc_f32_init, dsmc_f32_reset, dsmc_f32_step};
#else
FJ_DRIVE_F32_BRIDGE(dsmc, 0)
#endif
