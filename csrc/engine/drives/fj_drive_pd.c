/* Drive kind "pd" (and its single-precision twin "pd_f32"): the PD torque controller with the sliding-mode current
 * loop, switching the inverter directly (docs/controllers.md §1-2; the law is csrc/ctrl/fjc_pd.c). */
#include "fj_drive_impl.h"
#include "fjc_pd.h"

#if defined(FJ_LANES)
/* ------------------------------------------------------------------ the lanes (docs/batch.md §4): the law's
 * template on the lane images of its structs, in every lane the bits of the scalar step */
#include "fj_lanes_model_impl.h"
typedef struct {
    fj_vd k_p, k_d, i_max, T_s;
} fjc_pd_params_lanes;
typedef struct {
    fj_vd inv_i_max;
} fjc_pd_coeffs_lanes;
typedef struct {
    fj_vd i_q_ref;
} fjc_pd_state_lanes;
FJ_LANES_AT(fjc_pd_params, k_d);
FJ_LANES_AT(fjc_pd_params, i_max);
FJ_LANES_AT(fjc_pd_params, T_s);
FJ_LANES_SIZE(fjc_pd_params);
FJ_LANES_SIZE(fjc_pd_coeffs);
FJ_LANES_SIZE(fjc_pd_state);
#include "fj_lanes_inst_impl.h"
#include "fjc_pd_tpl_impl.h"

static void lanes_step(const void *p, const void *c, void *s, fj_vd t, const fjc_meas_lanes *in, fjc_out_lanes *out,
                       fj_cmd_lanes *cmd) {
    (void)t, (void)cmd;
    fjc_pd_law_lanes(p, c, s, in, out);
}
FJ_DRIVE_LANES(pd) = {"pd", lanes_step};
#elif !defined(FJC_SINGLE_PRECISION)
FJ_DRIVE_FITS(fjc_pd_coeffs, fj_drive_coeffs);
FJ_DRIVE_FITS(fjc_pd_state, fj_drive_state);

static fj_status init(void *params, void *coeffs, const fj_drive_env *env, double *band_d, double *band_q,
                      fj_error *err) {
    fjc_pd_params *p = params;
    p->T_s = env->T_u;
    if (fjc_pd_init(p, coeffs) != FJC_OK) {
        const fj_param_ref ps[] = {{"k_p", p->k_p, 1}, {"k_d", p->k_d, 1}, {"i_max", p->i_max, 0}, {"T_s", p->T_s, 0}};
        return fj_drive_bad(err, env->j, "pd", ps, 4);
    }
    /* current surfaces: b = 1/L */
    *band_d = *band_q = fj_drive_umax2(env) / env->joint->L;
    return FJ_OK;
}
static void reset(const void *p, const void *c, void *s, const fjc_meas *in0, fj_cmd *cmd) {
    (void)p, (void)c, (void)in0, (void)cmd;
    fjc_pd_reset(s);
}
static void step(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out, fj_cmd *cmd) {
    (void)t, (void)cmd;
    fjc_pd_step(p, c, s, in, out);
}
FJ_DRIVE(pd) = {"pd", FJ_OUT_SWITCH, 1, 1, "fjc_pd_params", "pd_f32", init, reset, step};

FJ_DRIVE_F32(pd, init, "k_p", "k_d", "i_max", "T_s") = {"pd_f32", FJ_OUT_SWITCH, 1, 1, "fjc_pd_params", NULL,
                                                        pd_f32_init, pd_f32_reset, pd_f32_step};
#else
FJ_DRIVE_F32_BRIDGE(pd, 0)
#endif
