/* The stages of one joint at t_k, inline for the sample loop (fj_step.c) and the building blocks that repeat one of
 * them (fj_sense_now.c), and the off-the-hot-path parts of the loop (fj_step_cold.c). Internal. */
#ifndef FJ_STAGES_IMPL_H
#define FJ_STAGES_IMPL_H
#include "fj_engine_impl.h"
#include "fj_integrator_impl.h"
#include "fj_record_impl.h"

/* ------------------------------------------------------------------ out of line (fj_step_cold.c) */
/* The inverter's over-current protection at t_k (fj_inverter_guard). A blocked sample: the drive does not run, the
 * inverter applies the zero vector (all lower switches on) in its own kind, with its transitions and losses
 * accounted. Returns 1 if blocked. */
int fj_stage_guard(const fj_model *m, fj_data *d, int j, const fjc_meas *truth);
/* the motor side of every ideal torque source set to its joint's tau_d of the sample (fj_plant_ideal_hold) */
void fj_ideal_hold(const fj_plant_coeffs *p, int n, double *x, const fjc_ref *const *rp);
/* Stop with the first non-finite state x_bad (at fail_t) and the last finite one x_last (at fail_t - T_s). */
fj_status fj_diverged(const fj_model *m, fj_data *d, const double *x_last, const double *x_bad);
/* The reference, measurement or drive output of sample k (the state x at t_k still finite) was not finite: stop at
 * t_k with that state; fail_src names which. */
fj_status fj_diverged_inputs(const fj_model *m, fj_data *d, const double *x, const fjc_ref *const *ref);
/* The q_ref column of the record rows row0 .. rec_count - 1 written by a piece of the loop that started at k0. */
void fj_record_motion(const fj_model *m, fj_data *d, int64_t k0, int64_t row0);

/* ------------------------------------------------------------------ the thermal stage (fj_step_thermal.c) */
/* n_samples samples without the thermal stage: the outer loop's pieces, or the sample loop of the model's kind
 * (fj_step.c). */
fj_status fj_run_samples(const fj_model *m, fj_data *d, int64_t n_samples);
/* n_samples samples of a model with a thermal network: fj_run_samples one sample at a time, each motor's network
 * advanced over the sample between them. */
fj_status fj_run_thermal(const fj_model *m, fj_data *d, int64_t n_samples);

/* ------------------------------------------------------------------ the stages of one joint at t_k */
/* sense: the true signals at t_k drive the plant's Park transform, the accumulators and the records; the drive sees
 * them through the sensing layer (identical under FJ_SENSE_IDEAL), with its reference */
static inline FJ_ALWAYS_INLINE void stage_sense(const fj_model *m, fj_data *d, int j, const double *dx,
                                                const fjc_ref *ref, const int planar2, fjc_meas *truth,
                                                fjc_meas *meas) {
    fj_measure_ideal_impl(&m->plant, d->x, dx, j, truth, !planar2);
    if (m->sensing[j].kind == FJ_SENSE_IDEAL) *meas = *truth; /* fj_sense's ideal path, without the call */
    else fj_sense(&m->sensing[j], &m->plant, j, &d->sens[j], d->k, d->x, truth, meas);
    meas->ref = *ref;
}

/* drive and inverter: the drive's update (every sample; a PWM inverter's at its update instants, where its duties
 * are taken), then the inverter's sample: the held (or mean) dq voltages, transitions, clipping and losses */
static inline FJ_ALWAYS_INLINE void stage_drive_inverter(const fj_model *m, fj_data *d, const fj_drive_def *def,
                                                         int j, double t, const fjc_meas *truth,
                                                         const fjc_meas *meas, const int guard) {
    const fj_inverter *ip = &m->plant.inverter[j];
    const fj_inverter_coeffs *ic = &m->inv_c[j];
    fj_inverter_state *is = &d->inv[j];
    fj_accum *a = &d->acc[j];
    fj_cmd *cmd = &d->cmd[j];
    fj_inverter_out o;
    /* the inverter's over-current protection, on the true phase currents at t_k (only with a rated peak current) */
    if (guard && ic->guard && fj_stage_guard(m, d, j, truth)) return;
    switch (ic->kind) {
    case FJ_INV_SWITCHED:
        def->step(&m->drive[j].p, &m->drive_c[j], &d->drive[j], t, meas, &d->out[j], cmd);
        fj_inverter_switched(ip, ic, is, d->k, d->out[j].s, truth->cos_e, truth->sin_e, truth->i_d, truth->i_q,
                             m->T_s, &d->u_d[j], &d->u_q[j], &o);
        break;
    case FJ_INV_AVERAGED:
        def->step(&m->drive[j].p, &m->drive_c[j], &d->drive[j], t, meas, &d->out[j], cmd);
        fj_inverter_averaged(ip, ic, is, cmd->u_d, cmd->u_q, truth->cos_e, truth->sin_e, truth->i_d, truth->i_q,
                             m->T_s, &d->u_d[j], &d->u_q[j], &o);
        a->n_dq_clipped += o.clipped;
        break;
    default: { /* FJ_INV_PWM, FJ_INV_PWM_AVERAGED */
        const int update = fj_inverter_begin(ic, is, d->k);
        if (update) {
            def->step(&m->drive[j].p, &m->drive_c[j], &d->drive[j], t, meas, &d->out[j], cmd);
            a->n_dq_clipped += cmd->clipped;
        }
        fj_inverter_pwm(ip, ic, is, d->k, update, cmd->duty, truth->cos_e, truth->sin_e, truth->i_d, truth->i_q,
                        m->T_s, &d->u_d[j], &d->u_q[j], &o);
        break;
    }
    }
    a->n_transitions += o.n_tr;
    if (ic->loss_on) {
        a->e_inv += o.e_loss;
        a->e_inv_sw += o.e_sw;
    }
}

/* the references of joints j at t (ref_src: the joint whose reference each joint shares) */
static inline FJ_ALWAYS_INLINE void eval_refs(const fj_model *m, fj_data *d, double t, const int *ref_src, fjc_ref *ref,
                                              const fjc_ref **rp, const int n) {
    for (int j = 0; j < n; ++j) {
        if (ref_src[j] == j) fj_ref_eval_impl(&m->ref[j], t, &d->ref_ext[j], &ref[j]);
        rp[j] = &ref[ref_src[j]];
    }
}

/* the planar fast path: the planar two-link arm with undamped joints and no ideal torque source, unless the n-joint
 * path is asked for */
static inline int fj_fast_path(const fj_model *m) {
    return m->plant.arm.kind == FJ_ARM_PLANAR2 && m->path == FJ_PATH_AUTO && !m->plant.c.damped &&
           !m->plant.c.ideal_any;
}
#endif
