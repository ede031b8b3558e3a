/* The lane units' view of the model (internal; docs/batch.md §2-3): the lane images of the parameter structs (each
 * 8-byte word of the scalar struct widened to a vector of FJ_LANES words, lane 0 first, so that a field keeps its
 * name and every double field becomes a vector), the per-sample lane structs of the drive interface, the lane
 * instances of the formula templates, and the lane interface of a drive plug-in. Included by the lane kernel
 * (fj_batch_lanes.c) and by the lane pass of each drive adapter that has lanes; both are compiled once per
 * instruction set with FJ_LANES and FJ_LANE_ISA defined. */
#ifndef FJ_LANES_MODEL_IMPL_H
#define FJ_LANES_MODEL_IMPL_H
#include <stddef.h>
#include "fj_engine_impl.h"
#include "fj_record_impl.h"
#include "fj_batch_impl.h"
#include "fj_lanes_impl.h"

#ifndef FJ_LANE_ISA
#error "a lane unit needs FJ_LANE_ISA (portable, avx2, avx512) from the build"
#endif
/* a lane unit's external names carry its instruction set: FJ_LSYM(fj_batch_run) is fj_batch_run_avx512 */
#define FJ_LCAT_(a, b) a##_##b
#define FJ_LCAT(a, b) FJ_LCAT_(a, b)
#define FJ_LSYM(name) FJ_LCAT(name, FJ_LANE_ISA)

/* ------------------------------------------------------------------ lane images of the parameter structs
 * FJ_LOFF(o): where the lane image holds lane 0's copy of the byte at scalar offset o. Every field of a lane struct
 * is checked to sit there (FJ_LANES_AT), so a field added to a scalar struct without its lane twin does not
 * compile; integer fields are lane 0's, padding keeps the words of the other lanes. */
#define FJ_LOFF(o) ((size_t)FJ_LANES * 8u * ((size_t)(o) / 8u) + (size_t)(o) % 8u)
#define FJ_LANES_AT(T, f) FJ_STATIC_ASSERT(offsetof(T##_lanes, f) == FJ_LOFF(offsetof(T, f)), T##_##f##_lanes)
#define FJ_LANES_SIZE(T) FJ_STATIC_ASSERT(sizeof(T##_lanes) == FJ_LANES * sizeof(T), T##_size_lanes)
/* the lane image's bytes from scalar field a to scalar field b (both 8-byte aligned), minus `used` bytes */
#define FJ_LGAP(T, a, b, used) (FJ_LOFF(offsetof(T, b)) - FJ_LOFF(offsetof(T, a)) - (used))

enum { FJ_LN = FJ_MAX_JOINTS };

typedef struct {
    fj_vd h, m22, m11_0, g1, g2;
} fj_planar2_consts_lanes;
FJ_LANES_AT(fj_planar2_consts, g2);
FJ_LANES_SIZE(fj_planar2_consts);

typedef struct {
    fj_planar2_consts_lanes arm2;
    fj_vd k_v[FJ_LN], k_c[FJ_LN];
    fj_vd inv_eps_c;
    fj_vd k[FJ_LN], d[FJ_LN];
    int damped, cs;
    char pad_[FJ_LGAP(fj_plant_coeffs, damped, inv_J, 8)];
    fj_vd inv_J[FJ_LN], gkt[FJ_LN], k_om[FJ_LN], R15[FJ_LN], inv_L[FJ_LN], Pg[FJ_LN], RL[FJ_LN], lamL[FJ_LN];
    /* ideal_any, ideal[]: the ideal drive, which the lanes refuse (fj_batch_supports) */
    char ints_[FJ_LANES * (sizeof(fj_plant_coeffs) - offsetof(fj_plant_coeffs, ideal_any))];
} fj_plant_coeffs_lanes;
FJ_LANES_AT(fj_plant_coeffs, k_v);
FJ_LANES_AT(fj_plant_coeffs, k_c);
FJ_LANES_AT(fj_plant_coeffs, inv_eps_c);
FJ_LANES_AT(fj_plant_coeffs, k);
FJ_LANES_AT(fj_plant_coeffs, d);
FJ_LANES_AT(fj_plant_coeffs, damped);
FJ_LANES_AT(fj_plant_coeffs, cs);
FJ_LANES_AT(fj_plant_coeffs, inv_J);
FJ_LANES_AT(fj_plant_coeffs, gkt);
FJ_LANES_AT(fj_plant_coeffs, k_om);
FJ_LANES_AT(fj_plant_coeffs, R15);
FJ_LANES_AT(fj_plant_coeffs, inv_L);
FJ_LANES_AT(fj_plant_coeffs, Pg);
FJ_LANES_AT(fj_plant_coeffs, RL);
FJ_LANES_AT(fj_plant_coeffs, lamL);
FJ_STATIC_ASSERT(offsetof(fj_plant_coeffs_lanes, ints_) == FJ_LOFF(offsetof(fj_plant_coeffs, ideal_any)),
                 fj_plant_coeffs_ideal_any_lanes);
FJ_LANES_SIZE(fj_plant_coeffs);

typedef struct {
    fj_vd k, d, J, gamma, k_omega, R, L, lambda0, P, theta_e0;
} fj_joint_lanes;
FJ_LANES_AT(fj_joint, theta_e0);
FJ_LANES_SIZE(fj_joint);

typedef struct {
    fj_vd V0, r_on, E_sw, U_ref, I_ref;
} fj_inverter_loss_lanes;
FJ_LANES_AT(fj_inverter_loss, I_ref);
FJ_LANES_SIZE(fj_inverter_loss);

typedef struct {
    int kind;
    char pad0_[FJ_LGAP(fj_inverter, kind, U0, 4)];
    fj_vd U0, f_pwm;
    int updates;
    char pad1_[FJ_LGAP(fj_inverter, updates, dead_time, 4)];
    fj_vd dead_time;
    fj_inverter_loss_lanes loss;
    fj_vd i_peak;
    int protection; /* the over-current protection's reaction: lane masks of the kernel (group_init) */
    char pad2_[FJ_LGAP(fj_inverter, i_peak, protection, sizeof(fj_vd)) + FJ_LANES * 8 - 4];
} fj_inverter_lanes;
FJ_LANES_AT(fj_inverter, U0);
FJ_LANES_AT(fj_inverter, f_pwm);
FJ_LANES_AT(fj_inverter, updates);
FJ_LANES_AT(fj_inverter, dead_time);
FJ_LANES_AT(fj_inverter, loss);
FJ_LANES_AT(fj_inverter, i_peak);
FJ_LANES_AT(fj_inverter, protection);
FJ_LANES_SIZE(fj_inverter);

typedef struct {
    int kind, loss_on;
    char pad0_[FJ_LGAP(fj_inverter_coeffs, kind, U_dc, 8)];
    fj_vd U_dc;
    fj_vm n_c, n_u;
    int updates;
    char pad1_[FJ_LGAP(fj_inverter_coeffs, updates, T_c, 4)];
    fj_vd T_c, T_u, half, dt_fpwm;
    int guard; /* the over-current protection's check: a lane mask of the kernel (group_init) */
    char pad2_[FJ_LANES * 8 - 4];
} fj_inverter_coeffs_lanes;
FJ_LANES_AT(fj_inverter_coeffs, U_dc);
FJ_LANES_AT(fj_inverter_coeffs, n_c);
FJ_LANES_AT(fj_inverter_coeffs, n_u);
FJ_LANES_AT(fj_inverter_coeffs, updates);
FJ_LANES_AT(fj_inverter_coeffs, T_c);
FJ_LANES_AT(fj_inverter_coeffs, dt_fpwm);
FJ_LANES_AT(fj_inverter_coeffs, guard);
FJ_LANES_SIZE(fj_inverter_coeffs);

/* the arm: its numbers as lane vectors; its integer fields (kind, n, the serial arm's derived axis and rotation
 * codes) are the structure, read from a lane's scalar arm (fj_arm_ctx_lanes.s) */
typedef struct {
    int kind, n;
    char pad0_[FJ_LGAP(fj_arm, kind, M1, 8)];
    fj_vd M1, M2, L1, L2, g;
    fj_vd R0[FJ_LN][9], p0[FJ_LN][3], axis[FJ_LN][3], mass[FJ_LN], com[FJ_LN][3], inertia[FJ_LN][6], gravity[3];
    int algo, ready;
    char pad1_[FJ_LGAP(fj_arm, algo, mc_, 8)];
    fj_vd mc_[FJ_LN][3], Io_[FJ_LN][6];
    char ints0_[FJ_LGAP(fj_arm, zaxis_, sg_, 0)]; /* zaxis_, allz_, fastR_, perm_ */
    fj_vd sg_[FJ_LN][3], k_v[FJ_LN], k_c[FJ_LN], eps_c;
    char ints1_[FJ_LANES * (sizeof(fj_arm) - offsetof(fj_arm, rcode_))]; /* rcode_ */
} fj_arm_lanes;
FJ_LANES_AT(fj_arm, M1);
FJ_LANES_AT(fj_arm, g);
FJ_LANES_AT(fj_arm, R0);
FJ_LANES_AT(fj_arm, p0);
FJ_LANES_AT(fj_arm, axis);
FJ_LANES_AT(fj_arm, mass);
FJ_LANES_AT(fj_arm, com);
FJ_LANES_AT(fj_arm, inertia);
FJ_LANES_AT(fj_arm, gravity);
FJ_LANES_AT(fj_arm, algo);
FJ_LANES_AT(fj_arm, mc_);
FJ_LANES_AT(fj_arm, Io_);
FJ_LANES_AT(fj_arm, sg_);
FJ_LANES_AT(fj_arm, k_v);
FJ_LANES_AT(fj_arm, k_c);
FJ_LANES_AT(fj_arm, eps_c);
FJ_LANES_SIZE(fj_arm);

typedef struct {
    int n;
    char pad0_[FJ_LGAP(fj_plant, n, arm, 4)];
    fj_arm_lanes arm;
    fj_joint_lanes joint[FJ_LN];
    fj_inverter_lanes inverter[FJ_LN];
    /* thermal[]: the motors' thermal networks, which the lanes refuse (fj_batch_supports) */
    char thermal_[FJ_LANES * FJ_LN * sizeof(fj_thermal)];
    fj_vd k_t[FJ_LN], u_max[FJ_LN];
    fj_plant_coeffs_lanes c;
} fj_plant_lanes;
FJ_LANES_AT(fj_plant, arm);
FJ_LANES_AT(fj_plant, joint);
FJ_LANES_AT(fj_plant, inverter);
FJ_STATIC_ASSERT(offsetof(fj_plant_lanes, thermal_) == FJ_LOFF(offsetof(fj_plant, thermal)), fj_plant_thermal_lanes);
FJ_LANES_AT(fj_plant, k_t);
FJ_LANES_AT(fj_plant, u_max);
FJ_LANES_AT(fj_plant, c);
FJ_LANES_SIZE(fj_plant);

typedef struct {
    fj_vd w[FJ_DRIVE_PARAMS_WORDS];
} fj_drive_params_lanes;
typedef struct {
    fj_vd w[FJ_DRIVE_COEFFS_WORDS];
} fj_drive_coeffs_lanes;
typedef struct {
    fj_vd w[FJ_DRIVE_STATE_WORDS];
} fj_drive_state_lanes;
FJ_LANES_SIZE(fj_drive_params);
FJ_LANES_SIZE(fj_drive_coeffs);
FJ_LANES_SIZE(fj_drive_state);

typedef struct {
    fj_plant_lanes plant;
    fj_drive_params_lanes drive_p[FJ_LN];
    fj_drive_coeffs_lanes drive_c[FJ_LN];
    fj_inverter_coeffs_lanes inv_c[FJ_LN];
    fj_vd T_s;
    fj_vd t_steady;
    fj_vd band_d[FJ_LN];
    fj_vd band_q[FJ_LN];
    fj_vm loss_on[FJ_LN];
    fj_vm record_every;
} fj_batch_params_lanes;
FJ_LANES_AT(fj_batch_params, plant);
FJ_LANES_AT(fj_batch_params, drive_p);
FJ_LANES_AT(fj_batch_params, drive_c);
FJ_LANES_AT(fj_batch_params, inv_c);
FJ_LANES_AT(fj_batch_params, T_s);
FJ_LANES_AT(fj_batch_params, t_steady);
FJ_LANES_AT(fj_batch_params, band_d);
FJ_LANES_AT(fj_batch_params, band_q);
FJ_LANES_AT(fj_batch_params, loss_on);
FJ_LANES_AT(fj_batch_params, record_every);
FJ_LANES_SIZE(fj_batch_params);

/* ------------------------------------------------------------------ per-sample lane structs (fjc.h, fj.h) */
typedef struct {
    fj_vd tau_d, tau_d_dot, tau_d_ddot, tau_d_dddot;
} fjc_ref_lanes;
typedef struct {
    fj_vd tau, tau_dot, tau_ddot;
    fj_vd i_d, i_q;
    fj_vd theta_e, cos_e, sin_e;
    fjc_ref_lanes ref;
} fjc_meas_lanes;
/* a drive's output: the switch states s_k as +1.0 / -1.0 (the int8_t of fjc_out converted) */
typedef struct {
    fj_vd s[3];
    fj_vd sigma_d, sigma_q, i_q_ref, aux;
} fjc_out_lanes;
typedef struct {
    fj_vd u_d, u_q;
    fj_vd duty[3];
    fj_vm clipped;
} fj_cmd_lanes;

/* ------------------------------------------------------------------ the lane instances of the templates */
#include "fj_lanes_inst_impl.h"
#include "fjc_transform_tpl_impl.h"
#include "fjc_switching_tpl_impl.h"
#define fjc_switching_law_lanes fjc_switching_law_impl_lanes
#include "fj_planar2_tpl_impl.h"
#include "fj_inverter_tpl_impl.h"

/* The arm behind the n-joint path, for the lanes: the arm's numbers (a), its structure (s: lane 0's scalar arm) and
 * each lane's scalar plant, for arms whose forward dynamics the lanes do lane by lane. */
typedef struct {
    const fj_arm_lanes *a;
    const fj_arm *s;
    const fj_plant *lane[FJ_LANES];
} fj_arm_ctx_lanes;

/* the serial arm's ABA with every axis +z, in lanes (fj_aba_lanes.c) */
void FJ_LSYM(fj_serial_aba_z_lanes)(const fj_arm_lanes *a, const fj_arm *as, const fj_vd *sq, const fj_vd *cq,
                                     const fj_vd *qd, const fj_vd *tau, const fj_vd *F, fj_vd *qdd);

/* q_ddot of every lane: the serial arm's +z ABA in lanes (the one the scalar dispatch fj_serial_forward_cs takes for
 * it), the planar arm's table entry in lanes (fj_planar2.c's forward: sin/cos of q1, q2 by fj_sincos_rr, then
 * fj_planar2_forward_cs with the constants fj_planar2_consts_init gives, which fj_plant_init kept in arm2), any
 * other arm by its own dispatch (fj_arm_forward_cs), lane by lane */
static inline void fj_arm_forward_cs_lanes(const fj_plant_coeffs_lanes *p, const fj_arm_ctx_lanes *arm,
                                           const fj_vd *q, const fj_vd *sq, const fj_vd *cq, const fj_vd *qd,
                                           const fj_vd *tau, const fj_vd *F, fj_vd *qdd) {
    const int n = arm->s->n;
    if (p->cs && arm->s->allz_ && arm->s->algo == FJ_SERIAL_ABA) {
        FJ_LSYM(fj_serial_aba_z_lanes)(arm->a, arm->s, sq, cq, qd, tau, F, qdd);
        return;
    }
    if (!p->cs && arm->s->kind == FJ_ARM_PLANAR2) {
        fj_vd s1, c1, s2, c2;
        fj_sincos_rr_lanes(q[0], &s1, &c1);
        fj_sincos_rr_lanes(q[1], &s2, &c2);
        fj_planar2_forward_cs_lanes(&p->arm2, s1, c1, s2, c2, qd, tau, F, qdd);
        return;
    }
    for (int l = 0; l < FJ_LANES; ++l) {
        double ql[FJ_MAX_JOINTS], sl[FJ_MAX_JOINTS], cl[FJ_MAX_JOINTS], qdl[FJ_MAX_JOINTS], tl[FJ_MAX_JOINTS],
            Fl[FJ_MAX_JOINTS], al[FJ_MAX_JOINTS];
        for (int i = 0; i < n; ++i) {
            ql[i] = q[i][l], qdl[i] = qd[i][l], tl[i] = tau[i][l], Fl[i] = F[i][l];
            if (p->cs) sl[i] = sq[i][l], cl[i] = cq[i][l];
        }
        fj_arm_forward_cs(&arm->lane[l]->c, &arm->lane[l]->arm, ql, sl, cl, qdl, tl, Fl, al);
        for (int i = 0; i < n; ++i) qdd[i][l] = al[i];
    }
}

#include "fj_plant_tpl_impl.h"
#include "fj_deriv_tpl_impl.h"

/* ------------------------------------------------------------------ the lane interface of a drive plug-in
 * A drive adapter (csrc/engine/drives/fj_drive_<name>.c) may give its kind lanes: in its lane pass (FJ_LANES
 * defined) it defines FJ_DRIVE_LANES(<name>) = {"<name>", step}, where step is one update of every lane of a group
 * with the lane images of its params, coeffs and state (the slot's words widened: cast to the lane twins of its own
 * structs) and writes out (and cmd for a dq or duty drive) like the scalar step, lane by lane the same bits. The
 * build collects these lines into the lane table of each instruction set; a kind without lanes is stepped lane by
 * lane through the drive table. */
typedef struct {
    const char *name;
    void (*step)(const void *params, const void *coeffs, void *state, fj_vd t, const fjc_meas_lanes *in,
                 fjc_out_lanes *out, fj_cmd_lanes *cmd);
} fj_drive_lanes_def;
#define FJ_DRIVE_LANES(name) const fj_drive_lanes_def FJ_LSYM(fj_drive_lanes_##name)

#endif
