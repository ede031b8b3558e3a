/* flexjoint simulator: the engine's public API (csrc/engine/), on top of the layer headers it includes.
 *
 * The Python front (cffi, ABI mode) reads this header and the ones it includes, in include order, so: plain C99
 * declarations only; preprocessor lines limited to include guards, #include, integer #defines and the
 * FJC_SINGLE_PRECISION conditional of fjc.h (the loader evaluates those).
 *
 * Symbols follow docs/model.md and docs/controllers.md (tau, tau_d, theta_e, i_q, k_t, ...). SI units.
 * Model/data split (MuJoCo style): fj_model is built once and is const during a run; fj_data holds state, inputs,
 * outputs, diagnostics and the failure report. Every field below is commented with its size and meaning. */
#ifndef FJ_H
#define FJ_H

#include <stdint.h>
#include "fjc.h"
#include "fjc_switching.h"
#include "fjc_pd.h"
#include "fjc_dsmc.h"
#include "fjc_sme.h"
#include "fjc_diff.h"
#include "fjc_pwm.h"
#include "fjc_foc.h"
#include "fj_dyn.h"
#include "fj_plant.h"
#include "fj_sense.h"
#include "fj_inverter.h"

#define FJ_NREC 36
#define FJ_MAGIC 1718249524
/* bound of reference magnitudes checked by fj_model_init: |amplitude|, |offset|, |table values| [N m], sine
 * frequency [Hz], |phase| [rad] */
#define FJ_REF_MAX 1000000

/* ------------------------------------------------------------------ references (fj_ref.c) */
typedef enum {
    FJ_REF_STEP = 0,     /* a = amplitude, b = step time: tau_d = a for t >= b, 0 before; derivatives 0 */
    FJ_REF_SINE = 1,     /* tau_d = a sin(2 pi b t + c) + d */
    FJ_REF_TABLE = 2,    /* uniform samples table[4*i + (0..3)] = tau_d, 3 derivatives at t0 + i*dt, linear interp. */
    FJ_REF_EXTERNAL = 3  /* the value in fj_data.ref_ext[j], set by the caller between fj_step calls */
} fj_ref_kind;

typedef struct {
    int kind;              /* fj_ref_kind */
    double a, b, c, d;     /* step / sine parameters (see fj_ref_kind) */
    const double *table;   /* FJ_REF_TABLE: n_table x 4 values, owned by the caller */
    int64_t n_table;
    double t0, dt;         /* FJ_REF_TABLE: time of row 0 [s], row spacing [s] */
} fj_ref;

/* ------------------------------------------------------------------ drives (the drive table, fj_drives.c)
 * Each joint has one drive slot. A drive kind is one entry of the table: its name (the scenario's controller type),
 * its output kind, init (validates the slot's parameters, derives coefficients and the diagnostics bands), reset
 * and step. The kind of a slot is its table index: fj_drive_find("dsmc"). */
typedef enum {
    FJ_OUT_SWITCH = 0,  /* phase switch states s_k in {-1, +1}, held over the sample (switched inverter) */
    FJ_OUT_DQ = 1,      /* dq voltages, held over the sample, through the averaged inverter (hexagon clip) */
    FJ_OUT_DUTY = 2     /* leg duty cycles on a PWM carrier: switching instants inside the sample (docs/drives.md) */
} fj_drive_output;

/* open-loop tables, rows i = (t_i, v0, v1, v2), times ascending:
 * open_switch: v = s1 s2 s3 held from t_i; open_dq: v0 = u_d, v1 = u_q linearly interpolated (v2 unused) */
typedef struct {
    const double *table;  /* n_table x 4 values, owned by the caller */
    int64_t n_table;
} fj_open_params;

/* The PWM carrier of an FJ_OUT_DUTY drive (docs/drives.md §1-2): the first member of its params struct. */
typedef struct {
    double f_pwm;       /* carrier frequency [Hz]; T_c = 1/f_pwm a whole (even, unless averaged) number of samples */
    double dead_time;   /* dead time t_d per leg [s], 0 <= t_d < T_c/2 */
    int modulation;     /* fjc_modulation */
    int updates;        /* duty updates per carrier period: 1 (at its start) or 2 (start and middle) */
    int averaged;       /* 0: exact switching instants; 1: the mean leg voltages held over each sample */
    int dt_comp;        /* 1: dead-time compensation of the duties (fjc_deadtime_comp) */
} fj_pwm;

/* open_pwm: a constant dq voltage command (modulated at the rotor angle of each update), or constant duties
 * (modulation FJC_MOD_DUTY) */
typedef struct {
    fj_pwm pwm;
    double u_d, u_q;                  /* [V] */
    double duty_a, duty_b, duty_c;    /* FJC_MOD_DUTY: leg duties in [0, 1] */
} fj_open_pwm_params;

/* foc: the outer loop choosing i_q* (i_d* = 0) */
typedef enum {
    FJ_FOC_OUTER_PD = 0,   /* the PD torque law of the pd drive (its i_q*) */
    FJ_FOC_OUTER_SME = 1,  /* the SME torque law of the sme drive (its i_q*) */
    FJ_FOC_OUTER_FF = 2    /* i_q* = tau_d / (gamma k_t): the inner loop alone, for tests */
} fj_foc_outer;

typedef struct {
    fj_pwm pwm;
    int outer;               /* fj_foc_outer */
    fjc_pd_params pd;        /* outer = PD (T_s set to the update period) */
    fjc_sme_params sme;      /* outer = SME (T_s set to the update period) */
    fjc_foc_params foc;      /* the current loop (T_s set to the update period; u_lim <= 0: the linear range) */
} fj_foc_drive_params;

typedef union {
    fjc_pd_params pd;
    fjc_dsmc_params dsmc;
    fjc_sme_params sme;
    fj_open_params open;
    fj_open_pwm_params open_pwm;
    fj_foc_drive_params foc;
} fj_drive_params;

/* storage of the single-precision drive kinds (pd_f32, dsmc_f32, sme_f32: the float build of the same controller
 * sources, fj_drives_f32.c): their float params + coeffs, and their float state */
#define FJ_F32_COEFFS 16
#define FJ_F32_STATE 4
typedef struct {
    fjc_pd_coeffs pd;
    fjc_sme_coeffs sme;
    fjc_foc_coeffs foc;
} fj_foc_drive_coeffs;

typedef union {
    fjc_pd_coeffs pd;
    fjc_dsmc_coeffs dsmc;
    fjc_sme_coeffs sme;
    float f32[FJ_F32_COEFFS];  /* pd_f32, dsmc_f32, sme_f32: float params and coeffs */
    fj_foc_drive_coeffs foc;
} fj_drive_coeffs;

typedef struct {
    fjc_pd_state pd;
    fjc_sme_state sme;
    fjc_foc_state foc;
} fj_foc_drive_state;

typedef union {
    fjc_pd_state pd;
    fjc_dsmc_state dsmc;
    fjc_sme_state sme;
    int64_t cursor;       /* open-loop tables: the row holding now */
    float f32[FJ_F32_STATE];  /* pd_f32, dsmc_f32, sme_f32: float state */
    fj_foc_drive_state foc;
} fj_drive_state;

/* Derived carrier timing of an FJ_OUT_DUTY slot (fj_model_init). */
typedef struct {
    int64_t n_c;          /* samples per carrier period */
    int64_t n_u;          /* samples per update period (n_c / updates) */
    double T_c;           /* carrier period [s] */
    double T_u;           /* update period [s] */
} fj_pwm_coeffs;

/* PWM state of an FJ_OUT_DUTY slot (fj_data). */
typedef struct {
    double duty_next[3];  /* computed at the last update instant, applied from the next one (computational delay) */
    double duty[3];       /* applied in the half carrier period in progress */
    double duty_prev[3];  /* applied in the previous half period (the dead time looks back t_d) */
    int8_t leg[3];        /* leg states (+1 / -1) at the end of the last sample */
    int8_t sign_i[3];     /* phase current signs at the start of this sample */
    int leg_valid;        /* leg[] holds a state (0 before the first sample) */
    double cos_e, sin_e;  /* the true angle at the start of this sample (the Park transform of the pieces) */
    int64_t n_clipped;    /* updates where the modulator or the voltage limit clipped the command */
    int n_bp;             /* exact mode: this sample's breakpoints (switching instants) after t_k [s] */
    double bp[16];
} fj_pwm_data;

typedef struct {
    int kind;             /* index in the drive table */
    fj_drive_params p;    /* the parameters of that kind (their T_s is set from the model's) */
} fj_drive;

/* ------------------------------------------------------------------ model */
typedef enum {
    FJ_PATH_AUTO = 0,     /* the specialized fast path where one exists (planar two-link arm), else the n-joint one */
    FJ_PATH_GENERIC = 1   /* always the n-joint path (for tests of it) */
} fj_path;

typedef struct {
    fj_plant plant;                       /* arm, joints, motors, inverters */
    fj_drive drive[FJ_MAX_JOINTS];        /* one drive slot per joint */
    fj_ref ref[FJ_MAX_JOINTS];            /* one torque reference per joint */
    fj_sensing sensing[FJ_MAX_JOINTS];    /* per-joint sensing layer (fj_sense.h); FJ_SENSE_IDEAL when zeroed */
    double T_s;                           /* controller sample time [s] */
    int n_sub;                            /* RK4 substeps per sample, 1 .. 1000 */
    int64_t record_every;                 /* record one sample in this many (>= 1) */
    double t_steady;                      /* start of the "steady" window of the online error accumulators [s] */
    int path;                             /* fj_path */
    /* derived by fj_model_init, do not set */
    int n;                                /* joints (plant.n) */
    int nx;                               /* 6 n physical states + 2 n energy accumulators */
    int magic;                            /* FJ_MAGIC after a successful fj_model_init */
    double band_d[FJ_MAX_JOINTS];         /* quasi-sliding band of sigma_d (docs/metrics.md); INFINITY: none */
    double band_q[FJ_MAX_JOINTS];         /* quasi-sliding band of sigma_q */
    fj_drive_coeffs drive_c[FJ_MAX_JOINTS]; /* derived coefficients of each slot's drive */
    fj_pwm_coeffs pwm_c[FJ_MAX_JOINTS];   /* FJ_OUT_DUTY slots: carrier timing */
    /* set by the caller (after the derived block, to keep the layout of the fields above) */
    fj_inverter_loss inverter[FJ_MAX_JOINTS]; /* inverter loss model per joint (fj_inverter.h); zero: no losses */
} fj_model;

/* Recorded variables, per record row and joint: rec[(row * FJ_NREC + var) * n + joint]. The names (lower case,
 * without the FJ_REC_ prefix) are the names of the variables in the Python results. */
typedef enum {
    FJ_REC_Q = 0, FJ_REC_Q_DOT, FJ_REC_THETA, FJ_REC_THETA_DOT, FJ_REC_I_D, FJ_REC_I_Q,
    FJ_REC_TAU, FJ_REC_TAU_DOT, FJ_REC_TAU_DDOT,
    FJ_REC_TAU_REF, FJ_REC_TAU_REF_DOT,
    FJ_REC_U_D, FJ_REC_U_Q,
    FJ_REC_SIGMA_D, FJ_REC_SIGMA_Q, FJ_REC_I_Q_REF, FJ_REC_AUX,
    FJ_REC_S1, FJ_REC_S2, FJ_REC_S3,
    FJ_REC_I_A, FJ_REC_I_B, FJ_REC_I_C,
    FJ_REC_EMF,
    FJ_REC_TAU_MEAS, FJ_REC_TAU_DOT_MEAS, FJ_REC_TAU_DDOT_MEAS,  /* what the controller saw (sensing layer) */
    /* the rest of what the controller saw (with the above, its whole fjc_meas but theta_e and tau_d_dddot, which no
     * switching controller reads): the golden vectors of tests/vectors/ (docs/embedded.md) */
    FJ_REC_TAU_REF_DDOT, FJ_REC_I_D_MEAS, FJ_REC_I_Q_MEAS, FJ_REC_COS_E_MEAS, FJ_REC_SIN_E_MEAS,
    FJ_REC_P_INV,                                               /* inverter loss power over the sample [W] */
    FJ_REC_V_A, FJ_REC_V_B, FJ_REC_V_C  /* phase terminal voltages, mean over the sample (PWM: with dead time) [V] */
} fj_rec_var;

/* Full-rate online accumulators per joint. */
typedef struct {
    double peak_abs_iq;          /* max |i_q| [A] */
    double peak_abs_emf;         /* max |lambda0 omega_e| [V] */
    int64_t n_emf_over;          /* samples with |lambda0 omega_e| > (4/3) U0 */
    int64_t n_transitions;       /* total phase switch transitions (sum over 3 phases) */
    int64_t n_out_band;          /* samples with |sigma_d| > band_d or |sigma_q| > band_q */
    int64_t n_dq_clipped;        /* FJ_OUT_DQ drives: samples where the averaged inverter clipped the command */
    double sum_e2;               /* sum over samples of (tau_d - tau)^2 */
    double sum_e2_steady;        /* same, t >= t_steady */
    double max_abs_e_steady;     /* max |tau_d - tau| for t >= t_steady */
    int64_t n_steady;            /* samples with t >= t_steady */
    double e_inv;                /* inverter loss energy (conduction + switching, fj_inverter.h) [J] */
    double e_inv_sw;             /* its switching part [J] */
} fj_accum;

/* What was not finite when fj_step returned FJ_ENONFINITE. FJ_FAIL_STATE: the state at fail_t (fail_x), the last
 * finite one in fail_x_prev; otherwise the state at t_k = fail_t was finite (fail_x = fail_x_prev = it) and that
 * sample's reference, measurement (sensing layer) or drive output was not. */
typedef enum {
    FJ_FAIL_STATE = 0,
    FJ_FAIL_REF = 1,
    FJ_FAIL_MEAS = 2,
    FJ_FAIL_OUT = 3
} fj_fail_src;

typedef struct {
    double x[FJ_MAX_STATE];            /* state, layout in fj_plant.h (8 n entries) */
    int64_t k;                         /* samples done; t = k T_s */
    double t;                          /* time [s] */
    int8_t s[FJ_MAX_JOINTS][3];        /* switch states held now */
    double u_d[FJ_MAX_JOINTS];         /* dq voltages held now [V] */
    double u_q[FJ_MAX_JOINTS];
    fjc_out out[FJ_MAX_JOINTS];        /* each drive's last output (switch states, surfaces, i_q*, aux) */
    fj_drive_state drive[FJ_MAX_JOINTS]; /* each drive's state */
    fj_accum acc[FJ_MAX_JOINTS];       /* full-rate accumulators */
    fj_sensor_state sens[FJ_MAX_JOINTS]; /* sensing state */
    fjc_ref ref_ext[FJ_MAX_JOINTS];    /* FJ_REF_EXTERNAL references: set between fj_step calls */
    /* recording buffer (owned by the caller) */
    double *rec;                       /* rec_capacity x FJ_NREC x n values */
    int64_t rec_capacity;              /* rows */
    int64_t rec_count;                 /* rows written */
    /* failure report */
    double fail_t;                     /* time of the first non-finite state [s] */
    int64_t fail_k;
    double fail_x[FJ_MAX_STATE];       /* the first non-finite state, at fail_t */
    double fail_x_prev[FJ_MAX_STATE];  /* the last finite state, at fail_t - T_s */
    fj_error err;                      /* the offending field after FJ_EARG / FJ_EKIND */
    int magic;                         /* FJ_MAGIC after a successful fj_data_reset */
    fj_pwm_data pwm[FJ_MAX_JOINTS];    /* FJ_OUT_DUTY slots: duties and leg states */
    double p_inv[FJ_MAX_JOINTS];       /* inverter loss power of the last sample [W] */
    double v_leg[FJ_MAX_JOINTS][3];    /* FJ_OUT_DUTY slots: mean terminal voltages over the last sample [V] */
    int fail_src;                      /* fj_fail_src after FJ_ENONFINITE: what was not finite */
} fj_data;

/* ------------------------------------------------------------------ engine */
/* Validates the model and derives its coefficients (plant, drives, sensing, references).
 * @pre m and d non-NULL. On FJ_EARG / FJ_EKIND, d->err names the field, its value and the allowed range. */
fj_status fj_model_init(fj_model *m, fj_data *d);
/* Zero the data (keeping its record buffer), set the initial state x0 (6 n entries), reset drives, sensing and
 * accumulators. @pre fj_model_init(m) succeeded (else FJ_EINIT). */
fj_status fj_data_reset(const fj_model *m, fj_data *d, const double *x0, int nx0);
/* Advance n_samples samples (sample -> compute -> hold, RK4); callable repeatedly, with d->ref_ext (and the record
 * buffer) changed between calls. Stops early with FJ_ENONFINITE (d->fail_*). @pre fj_data_reset(m, d) succeeded. */
fj_status fj_step(const fj_model *m, fj_data *d, int64_t n_samples);
/* The same as fj_step (the name of earlier versions). */
fj_status fj_run(const fj_model *m, fj_data *d, int64_t n_samples);

/* The drive table: number of kinds, name of kind i (NULL if out of range), its fj_drive_output, whether it is a
 * closed-loop torque controller (the sliding-band metrics apply), and the kind of a name (-1 if unknown). */
int fj_drive_count(void);
const char *fj_drive_name(int kind);
int fj_drive_output_of(int kind);
int fj_drive_closed_loop(int kind);
int fj_drive_find(const char *name);

/* ------------------------------------------------------------------ building blocks (for tests and users) */
/* Evaluate a reference at time t (FJ_REF_EXTERNAL: zero; the engine reads fj_data.ref_ext). */
void fj_ref_eval(const fj_ref *r, double t, fjc_ref *out);

/* ABI check for the Python loader: sizeof of the public structs (0 fj_model, 1 fj_data, 2 fjc_meas, 3 fjc_out,
 * 4 fj_drive, 5 fj_ref, 6 fj_plant, 7 fj_sensing); -1 otherwise. */
int64_t fj_sizeof(int which);
/* The library's version, the same string as the Python package's. */
const char *fj_version(void);

#endif
