/* The drive plug-in interface (internal): what one adapter file of csrc/engine/drives/ defines, and the helpers
 * adapters share. A drive is the firmware of one joint's inverter: it reads what the sensing layer gives (fjc_meas,
 * the reference included) and commands the inverter with switch states, dq voltages or leg duties.
 *
 * An adapter file fj_drive_<name>.c defines one table entry with FJ_DRIVE(<name>) (and, for a law of
 * csrc/ctrl/ whose params, coeffs and state are fjc_real only, its single-precision twin <name>_f32 with
 * FJ_DRIVE_F32 and FJ_DRIVE_F32_BRIDGE). The build collects every FJ_DRIVE / FJ_DRIVE_F32 line of the folder into
 * the drive table (a generated fj_drive_table.c): nothing else lists the kinds. Every adapter file is compiled twice:
 * as is, and with FJC_SINGLE_PRECISION, where only its FJ_DRIVE_F32_BRIDGE part (the float code an MCU runs,
 * docs/embedded.md) is compiled; this header then offers nothing of the double-precision engine. */
#ifndef FJ_DRIVE_IMPL_H
#define FJ_DRIVE_IMPL_H

#include <stdint.h>

#ifndef FJC_SINGLE_PRECISION
/* ================================================================== the double-precision side */
#include "fj.h"
#include "fj_base_impl.h"
#include "fjc_pwm.h"
#include "fjc_transform_impl.h"
#include <math.h>
#include <stdio.h>
#include <string.h>

/* What a drive knows about its joint at init (its firmware's configuration): fixed for the run. */
typedef struct {
    int j;                          /* joint index */
    double T_s;                     /* the engine's sample period [s] */
    double T_u;                     /* the drive's update period: T_s, or a PWM inverter's T_c/updates [s] */
    const fj_joint *joint;          /* its joint and motor (docs/model.md §3-4) */
    const fj_inverter *inv;         /* its inverter (bus voltage U0, dead time, carrier) */
    const fj_inverter_coeffs *inv_c;
    double k_t;                     /* its motor's torque constant (3/2) P lambda0 [N m/A] */
    double u_max;                   /* (4/3) U0, the dq voltage of an active switching vector [V] */
} fj_drive_env;

/* One drive kind. params, coeffs, state point into the slot's opaque storage (fj_drive_params, fj_drive_coeffs,
 * fj_drive_state of fj.h), which the adapter casts to its own structs (checked to fit with FJ_DRIVE_FITS). */
typedef struct {
    const char *name;        /* the scenario's controller type: "pd", "dsmc", ... */
    int output;              /* fj_drive_output: what it commands the inverter with */
    int tracks_tau;          /* it controls the joint torque to tau_d (a torque-reference excitation applies) */
    int sliding;             /* it has sliding surfaces sigma_d, sigma_q: the quasi-sliding band metrics apply */
    const char *params_type; /* the C type of its params (the Python front fills them through it); NULL: none */
    const char *twin;        /* the name of its single-precision twin kind, NULL: none */
    /* Validate params (setting its T_s, if it has one, from env->T_u), derive coeffs and the quasi-sliding bands
     * (INFINITY when it has none). On error: FJ_EARG with err naming "ctrl[j].<name>.<field> (must be <range>)". */
    fj_status (*init)(void *params, void *coeffs, const fj_drive_env *env, double *band_d, double *band_q,
                      fj_error *err);
    /* Reset the state from the first measurement; a duty drive may set cmd->duty, its duties from t = 0 (they are
     * 1/2 otherwise). NULL: nothing to reset. */
    void (*reset)(const void *params, const void *coeffs, void *state, const fjc_meas *in0, fj_cmd *cmd);
    /* One update at time t with the measurement `in` (the reference included): writes out (FJ_OUT_SWITCH: its s[]
     * are the switch states; the diagnostics sigma_d, sigma_q, i_q*, aux) and, for FJ_OUT_DQ, cmd->u_d, cmd->u_q,
     * for FJ_OUT_DUTY cmd->duty (taken by the inverter for its next update period) and cmd->clipped. A duty drive
     * is called at the carrier's update instants only, every other drive at every sample. */
    void (*step)(const void *params, const void *coeffs, void *state, double t, const fjc_meas *in, fjc_out *out,
                 fj_cmd *cmd);
} fj_drive_def;

/* the definition of drive kind <name> (the line the build collects into the table) */
#define FJ_DRIVE(name) const fj_drive_def fj_drive_##name
/* a struct fits the slot's storage */
#define FJ_DRIVE_FITS(T, store) FJ_STATIC_ASSERT(sizeof(T) <= sizeof(store), T##_fits_##store)

/* "ctrl[j].<kind>": the prefix of a drive's field names in errors */
static inline fj_status fj_drive_bad(fj_error *err, int j, const char *kind, const fj_param_ref *ps, int np) {
    char prefix[32];
    snprintf(prefix, sizeof prefix, "ctrl[%d].%s", j, kind);
    return fj_bad_param(err, prefix, ps, np);
}
static inline fj_status fj_drive_range(fj_error *err, int j, const char *kind, const char *field,
                                       const char *range, double v) {
    char f[64];
    snprintf(f, sizeof f, "ctrl[%d].%s.%s", j, kind, field);
    return fj_err_set(err, f, range, v);
}

/* The quasi-sliding band of a surface (docs/metrics.md) is band = 2 b (4/3) U0 T_s: twice the largest change the
 * control can make to sigma in one sample, with b = d sigma_dot / d u of the plant (1/L for a current surface,
 * k gamma k_t / (J L) for s_tau, kappa / L for DSMC's s_d). This is its factor 2 (4/3) U0 T_s [V s]. */
static inline double fj_drive_umax2(const fj_drive_env *env) { return env->u_max * env->T_s * 2.0; }

/* Duties of the alpha-beta command (u_a, u_b) on the joint's PWM bridge: fjc_modulate at the bus voltage U0, then
 * the dead-time compensation d_k += sign(i_k) t_d f_pwm from the measured phase currents if dt_comp (docs/drives.md
 * §1-2). Returns 1 when the modulator clipped the command. */
typedef struct {
    double U0;        /* bus: each leg at +U0 or -U0 [V] */
    double dt_fpwm;   /* dead time x f_pwm [-] */
    int modulation;   /* fjc_modulation */
    int dt_comp;      /* dead-time compensation on */
} fj_pwm_mcu;
static inline void fj_pwm_mcu_init(const fj_drive_env *env, int modulation, int dt_comp, fj_pwm_mcu *c) {
    c->U0 = env->inv->U0;
    c->dt_fpwm = env->inv_c->dt_fpwm;
    c->modulation = modulation;
    c->dt_comp = dt_comp;
}
static inline void fj_pwm_mcu_compensate(const fj_pwm_mcu *c, const fjc_meas *in, double duty[3]) {
    if (c->dt_comp && c->dt_fpwm > 0.0) {
        double ia, ib, ip[3];
        fjc_inv_park(in->cos_e, in->sin_e, in->i_d, in->i_q, &ia, &ib);
        fjc_inv_clarke(ia, ib, ip);
        fjc_deadtime_comp(ip, c->dt_fpwm, duty);
    }
}
static inline int fj_pwm_mcu_duties(const fj_pwm_mcu *c, const fjc_meas *in, double ua, double ub, double duty[3]) {
    const int over = fjc_modulate(c->modulation, ua, ub, c->U0, duty);
    fj_pwm_mcu_compensate(c, in, duty);
    return over;
}

/* The init and step of a drive without parameters or state that commands u_d = u_q = 0 (fj_drive.c): the kinds
 * "short" and "ideal" (whose joint the engine makes an ideal torque source) share them. */
fj_status fj_drive_zero_init(void *params, void *coeffs, const fj_drive_env *env, double *band_d, double *band_q,
                             fj_error *err);
void fj_drive_zero_step(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out,
                        fj_cmd *cmd);

/* ------------------------------------------------------------------ single-precision twins
 * FJ_DRIVE_F32(name, fields...) defines the kind <name>_f32: the same law, computed by the float build of its
 * csrc/ctrl/ source (fjcf_<name>_*, compiled with FJC_SINGLE_PRECISION: what an MCU with a single-precision FPU
 * runs). Its params are the double kind's struct (fjc_real only), rounded to float at init (a value that does not
 * survive the rounding is refused, naming its field); the measurement is rounded to float every sample, the outputs
 * widened back; the bands are the double kind's. Only fixed-width types cross between the two builds. */
/* the first of the n double params v (names) that does not survive the rounding to float (overflow to inf, or a
 * non-zero value flushed to 0) is named in err: returns 1; 0 if none */
int fj_f32_check(fj_error *err, int j, const char *kind, const char *const *names, const double *v, int n);
/* the float init rejected what the double one accepted (a derived coefficient out of float range) */
fj_status fj_f32_range(fj_error *err, int j, const char *kind, double T_s);
/* the float side, defined by FJ_DRIVE_F32_BRIDGE(name) in the float pass of the same file */
#define FJ_F32_PROTOS(name)                                                                                       \
    int fjf_##name##_init(const double *p, float *cs);                                                            \
    void fjf_##name##_reset(float *ss, const float *in0);                                                         \
    void fjf_##name##_step(const float *cs, float *ss, const float *in, int8_t s[3], float o[4]);

/* the measurement rounded to float (the 12 fields of fjc_meas in order), the float outputs widened back */
void fj_f32_meas(const fjc_meas *in, float f[12]);
void fj_f32_out(const float o[4], fjc_out *out);

/* base_init: the double kind's init (validation, bands); the names of the params' fields, in order (T_s last) */
#define FJ_DRIVE_F32(name, base_init, ...)                                                                        \
    FJ_F32_PROTOS(name)                                                                                           \
    static const char *const name##_f32_fields[] = {__VA_ARGS__};                                                 \
    static fj_status name##_f32_init(void *p, void *c, const fj_drive_env *env, double *bd, double *bq,          \
                                     fj_error *err) {                                                             \
        fj_drive_coeffs dc;                                                                                       \
        const fj_status st = base_init(p, &dc, env, bd, bq, err);                                                 \
        if (st != FJ_OK) return st;                                                                               \
        enum { NF = (int)(sizeof name##_f32_fields / sizeof name##_f32_fields[0]) };                              \
        if (fj_f32_check(err, env->j, #name "_f32", name##_f32_fields, (const double *)p, NF)) return FJ_EARG;    \
        if (fjf_##name##_init((const double *)p, (float *)c))                                                     \
            return fj_f32_range(err, env->j, #name "_f32", env->T_u);                                             \
        return FJ_OK;                                                                                             \
    }                                                                                                             \
    static void name##_f32_reset(const void *p, const void *c, void *s, const fjc_meas *in0, fj_cmd *cmd) {      \
        (void)p, (void)c, (void)cmd;                                                                              \
        float f[12];                                                                                              \
        fj_f32_meas(in0, f);                                                                                      \
        fjf_##name##_reset((float *)s, f);                                                                        \
    }                                                                                                             \
    static void name##_f32_step(const void *p, const void *c, void *s, double t, const fjc_meas *in, fjc_out *out, \
                                fj_cmd *cmd) {                                                                    \
        (void)p, (void)t, (void)cmd;                                                                              \
        float f[12], o[4];                                                                                        \
        fj_f32_meas(in, f);                                                                                       \
        fjf_##name##_step((const float *)c, (float *)s, f, out->s, o);                                            \
        fj_f32_out(o, out);                                                                                       \
    }                                                                                                             \
    FJ_DRIVE_FITS(fjc_##name##_params, fj_drive_params);                                                         \
    const fj_drive_def fj_drive_##name##_f32

#else
/* ================================================================== the single-precision side (FJC_SINGLE_PRECISION)
 * Only the float build of the law and fixed-width types: fj.h's structs would change layout here. */
#include "fjc.h"
#include "fj_base.h"
#include <string.h>
#ifdef FJ_H
#error "the float pass of a drive adapter must not see fj.h"
#endif

/* the storage the double side reserves for a twin's params + coeffs and its state (fj_base.h) */
#define FJ_F32_COEFFS_BYTES (FJ_DRIVE_COEFFS_WORDS * 8)
#define FJ_F32_STATE_BYTES (FJ_DRIVE_STATE_WORDS * 8)

/* fjc_meas of the float build: 12 floats in the order of the double build's 12 doubles */
typedef char fj_f32_meas_is_12_floats[(sizeof(fjc_meas) == 12 * sizeof(float)) ? 1 : -1];

/* The float side of FJ_DRIVE_F32(name): params rounded from the double ones (the struct of fjc_real only, so field
 * by field in order), the law's init, reset (RESET_TAKES_MEAS: its reset takes the first measurement), step. */
#define FJ_DRIVE_F32_BRIDGE(name, RESET_TAKES_MEAS)                                                                \
    typedef struct {                                                                                               \
        fjc_##name##_params p;                                                                                     \
        fjc_##name##_coeffs c;                                                                                     \
    } name##_f32_store;                                                                                            \
    typedef char name##_f32_fits[(sizeof(name##_f32_store) <= FJ_F32_COEFFS_BYTES &&                              \
                                  sizeof(fjc_##name##_state) <= FJ_F32_STATE_BYTES) ? 1 : -1];                     \
    int fjf_##name##_init(const double *p, float *cs);                                                             \
    int fjf_##name##_init(const double *p, float *cs) {                                                            \
        name##_f32_store *b = (name##_f32_store *)(void *)cs;                                                      \
        float *f = (float *)(void *)&b->p;                                                                         \
        for (unsigned i = 0; i < sizeof b->p / sizeof(float); ++i) f[i] = (float)p[i];                              \
        return fjc_##name##_init(&b->p, &b->c) == FJC_OK ? 0 : 1;                                                  \
    }                                                                                                              \
    void fjf_##name##_reset(float *ss, const float *in0);                                                          \
    void fjf_##name##_reset(float *ss, const float *in0) {                                                         \
        fjc_meas m;                                                                                                \
        memcpy(&m, in0, sizeof m);                                                                                 \
        (void)m;                                                                                                   \
        FJ_F32_RESET_##RESET_TAKES_MEAS(name, ss, &m);                                                             \
    }                                                                                                              \
    void fjf_##name##_step(const float *cs, float *ss, const float *in, int8_t s[3], float o[4]);                  \
    void fjf_##name##_step(const float *cs, float *ss, const float *in, int8_t s[3], float o[4]) {                 \
        const name##_f32_store *b = (const name##_f32_store *)(const void *)cs;                                    \
        fjc_meas m;                                                                                                \
        fjc_out r;                                                                                                 \
        memcpy(&m, in, sizeof m);                                                                                  \
        fjc_##name##_step(&b->p, &b->c, (fjc_##name##_state *)(void *)ss, &m, &r);                                 \
        s[0] = r.s[0], s[1] = r.s[1], s[2] = r.s[2];                                                               \
        o[0] = r.sigma_d, o[1] = r.sigma_q, o[2] = r.i_q_ref, o[3] = r.aux;                                        \
    }
#define FJ_F32_RESET_0(name, ss, m) fjc_##name##_reset((fjc_##name##_state *)(void *)(ss))
#define FJ_F32_RESET_1(name, ss, m) fjc_##name##_reset((fjc_##name##_state *)(void *)(ss), (m))
#endif

#endif
