/* flexjoint simulator: the engine's public API (csrc/engine/), on top of the layer headers it includes.
 *
 * The Python front (cffi, ABI mode) reads every installed header (this one first), following the include lines, so
 * the public headers hold plain C99 declarations only; preprocessor lines limited to include guards, #include,
 * integer #defines and the FJC_SINGLE_PRECISION conditional of fjc.h (the loader evaluates those). Headers named
 * *_impl.h are internal: not installed, never read by the loader.
 *
 * Symbols follow docs/model.md and docs/controllers.md (tau, tau_d, theta_e, i_q, k_t, ...). SI units.
 * Model/data split (MuJoCo style): fj_model is built once and is const during a run; fj_data holds state, inputs,
 * outputs, diagnostics and the failure report. Every field below is commented with its size and meaning. */
#ifndef FJ_H
#define FJ_H

#include <stdint.h>
#include "fj_base.h"
#include "fjc.h"
#include "fj_dyn.h"
#include "fj_plant.h"
#include "fj_inverter.h"
#include "fj_sense.h"
#include "fj_task.h"

#define FJ_NREC 39
#define FJ_MAGIC 1718249524
/* bound of reference magnitudes checked by fj_model_init: |amplitude|, |offset|, |table values| [N m], sine
 * frequency [Hz], |phase| [rad] */
#define FJ_REF_MAX 1000000
/* most rows a table (a reference's, an open-loop drive's) may have: 2^40 (about 35 TB of doubles), so that row
 * arithmetic never overflows */
#define FJ_TABLE_MAX_ROWS 1099511627776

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

/* ------------------------------------------------------------------ drives (the drive table, engine/drives/)
 * Each joint has one drive slot: a kind (its index in the drive table, fj_drive_find("dsmc")) and its parameters,
 * stored opaquely: the struct of that kind (C type fj_drive_params_type(kind), e.g. fjc_pd_params) at the start of
 * p. A drive commands its joint's inverter (fj_plant.inverter[j]) with what fj_drive_output_of(kind) says. */
typedef struct {
    double w[FJ_DRIVE_PARAMS_WORDS];
} fj_drive_params;
typedef struct {
    double w[FJ_DRIVE_COEFFS_WORDS];
} fj_drive_coeffs;
typedef struct {
    double w[FJ_DRIVE_STATE_WORDS];
} fj_drive_state;

typedef struct {
    int kind;             /* index in the drive table */
    fj_drive_params p;    /* the parameters of that kind (their T_s is set from the model's at init) */
} fj_drive;

/* What a drive commands its inverter with, besides the switch states of an FJ_OUT_SWITCH drive (fjc_out.s). */
typedef struct {
    double u_d, u_q;      /* FJ_OUT_DQ: dq voltages [V] */
    double duty[3];       /* FJ_OUT_DUTY: leg duties in [0, 1], taken at the carrier's update instants */
    int clipped;          /* FJ_OUT_DUTY: the modulator or the voltage limit clipped this update's command */
} fj_cmd;

/* ------------------------------------------------------------------ model */
typedef enum {
    FJ_PATH_AUTO = 0,     /* the specialized fast path where one exists (planar two-link arm), else the n-joint one */
    FJ_PATH_GENERIC = 1   /* always the n-joint path (for tests of it) */
} fj_path;

/* What fj_model_init saw of the kinds and tables that size and index the run, kept so that every entry point can
 * refuse a model changed after it (a changed field of this list needs fj_model_init again). */
typedef struct {
    int n;
    int arm_kind, drive_kind[FJ_MAX_JOINTS], inverter_kind[FJ_MAX_JOINTS], ref_kind[FJ_MAX_JOINTS];
    const double *ref_table[FJ_MAX_JOINTS];
    int64_t ref_n_table[FJ_MAX_JOINTS];
    int outer_kind;
    int64_t outer_every, outer_n_motion;
    const double *outer_motion;
    int thermal_kind[FJ_MAX_JOINTS];
} fj_model_seen;

typedef struct {
    fj_plant plant;                       /* arm, joints, motors, inverters */
    fj_drive drive[FJ_MAX_JOINTS];        /* one drive slot per joint */
    fj_ref ref[FJ_MAX_JOINTS];            /* one torque reference per joint (unused under an outer loop) */
    fj_outer outer;                       /* the robot-level outer loop (fj_task.h): it gives every joint's tau_d;
                                           * FJ_OUTER_NONE when zeroed (then ref[] does) */
    fj_sensing sensing[FJ_MAX_JOINTS];    /* per-joint sensing layer (fj_sense.h); FJ_SENSE_IDEAL when zeroed */
    double T_s;                           /* sample period of the engine and the drives [s] */
    int n_sub;                            /* RK4 substeps per sample (per piece of a split sample), 1 .. 1000 */
    int64_t record_every;                 /* record one sample in this many (>= 1) */
    double t_steady;                      /* start of the "steady" window of the online error accumulators [s] */
    int path;                             /* fj_path */
    /* derived by fj_model_init, do not set */
    int n;                                /* joints (plant.n) */
    int nx;                               /* 6 n physical states + 2 n energy accumulators */
    int magic;                            /* FJ_MAGIC after a successful fj_model_init */
    int split;                            /* some inverter switches inside the sample (FJ_INV_PWM): pieces */
    double band_d[FJ_MAX_JOINTS];         /* quasi-sliding band of sigma_d (docs/metrics.md); INFINITY: none */
    double band_q[FJ_MAX_JOINTS];         /* quasi-sliding band of sigma_q */
    fj_drive_coeffs drive_c[FJ_MAX_JOINTS]; /* each slot's drive coefficients */
    fj_inverter_coeffs inv_c[FJ_MAX_JOINTS]; /* each joint's inverter: resolved kind, carrier timing */
    fj_thermal_coeffs th_c[FJ_MAX_JOINTS];   /* each motor's thermal network stepped over one sample (T_s) */
    fj_model_seen seen;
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
    FJ_REC_V_A, FJ_REC_V_B, FJ_REC_V_C, /* phase terminal voltages, mean over the sample (PWM: with dead time) [V] */
    FJ_REC_Q_REF,                       /* the outer loop's motion q_d at t_k [rad]; 0 without an outer loop */
    FJ_REC_T_W, FJ_REC_T_H              /* winding and housing temperature at t_k [C]; 0 without a thermal network */
} fj_rec_var;

/* Full-rate online accumulators per joint. */
typedef struct {
    double peak_abs_iq;          /* max |i_q| [A] */
    double peak_abs_emf;         /* max |lambda0 omega_e| [V] */
    int64_t n_emf_over;          /* samples with |lambda0 omega_e| > (4/3) U0 */
    int64_t n_transitions;       /* total phase switch transitions (sum over 3 phases) */
    int64_t n_out_band;          /* samples with |sigma_d| > band_d or |sigma_q| > band_q */
    int64_t n_updates;           /* drive updates (every sample; a PWM drive's at the carrier's update instants) */
    int64_t n_dq_clipped;        /* updates whose command the averaged inverter or a PWM drive's modulator clipped */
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

/* The run's data, grouped by the stage of fj_step that writes it (sense -> task -> drive -> inverter -> account ->
 * integrate -> thermal). */
typedef struct {
    /* integrate */
    double x[FJ_MAX_STATE];            /* state, layout in fj_plant.h (8 n entries) */
    int64_t k;                         /* samples done; t = k T_s */
    double t;                          /* time [s] */
    /* sense */
    fj_sensor_state sens[FJ_MAX_JOINTS]; /* sensing state */
    fjc_ref ref_ext[FJ_MAX_JOINTS];    /* FJ_REF_EXTERNAL references: set between fj_step calls */
    /* task */
    fj_outer_state outer;              /* the outer loop's held output (every joint's tau_d) */
    /* drive */
    fjc_out out[FJ_MAX_JOINTS];        /* each drive's last output (switch states, surfaces, i_q*, aux) */
    fj_cmd cmd[FJ_MAX_JOINTS];         /* each drive's last command (dq voltages, duties) */
    fj_drive_state drive[FJ_MAX_JOINTS]; /* each drive's state */
    /* inverter */
    fj_inverter_state inv[FJ_MAX_JOINTS]; /* each joint's inverter: switch/leg states, duty registers, losses */
    double u_d[FJ_MAX_JOINTS];         /* dq voltages applied over the last sample [V] (PWM: its mean) */
    double u_q[FJ_MAX_JOINTS];
    /* account */
    fj_accum acc[FJ_MAX_JOINTS];       /* full-rate accumulators */
    /* thermal (after integrate; docs/thermal.md §3) */
    fj_thermal_state th[FJ_MAX_JOINTS]; /* each motor's thermal network: temperatures, peak, loss, and R(T_w) and
                                        * k_t(T_m) / k_t of the next sample */
    double *rec;                       /* recording buffer (owned by the caller): rec_capacity x FJ_NREC x n values */
    int64_t rec_capacity;              /* rows */
    int64_t rec_count;                 /* rows written */
    /* failure report */
    double fail_t;                     /* time of the first non-finite state [s] */
    int64_t fail_k;
    double fail_x[FJ_MAX_STATE];       /* the first non-finite state, at fail_t */
    double fail_x_prev[FJ_MAX_STATE];  /* the last finite state, at fail_t - T_s */
    int fail_src;                      /* fj_fail_src after FJ_ENONFINITE: what was not finite */
    fj_error err;                      /* the offending field after FJ_EARG / FJ_EKIND */
    int magic;                         /* FJ_MAGIC after a successful fj_data_reset */
} fj_data;

/* ------------------------------------------------------------------ engine */
/* Validates the model and derives its coefficients (plant, inverters, drives, sensing, references).
 * @pre m and d non-NULL. On FJ_EARG / FJ_EKIND, d->err names the field, its value and the allowed range. */
fj_status fj_model_init(fj_model *m, fj_data *d);
/* Zero the data (keeping its record buffer), set the initial state x0 (6 n entries), reset inverters, drives,
 * sensing and accumulators. @pre fj_model_init(m) succeeded (else FJ_EINIT). */
fj_status fj_data_reset(const fj_model *m, fj_data *d, const double *x0, int nx0);
/* Advance n_samples samples (sense -> task -> drive -> inverter -> account -> integrate, RK4, -> thermal with a
 * thermal network); callable repeatedly, with
 * d->ref_ext (and the record buffer) changed between calls. Stops early with FJ_ENONFINITE (d->fail_*).
 * @pre fj_data_reset(m, d) succeeded. */
fj_status fj_step(const fj_model *m, fj_data *d, int64_t n_samples);
/* The measurement (with its reference) each joint's drive sees at the next sample t_k = d->k T_s, computed as
 * fj_step's sense stage computes it, bit for bit (the sensing layer's reading of that sample is then the one fj_step
 * uses): meas[j] for j < n. For a caller that computes a drive's command between fj_step calls (the external drives
 * of engine/drives/fj_drive_external.h, flexjoint's Python controllers). @pre fj_data_reset(m, d); n_meas >= n. */
fj_status fj_sense_now(const fj_model *m, fj_data *d, fjc_meas *meas, int n_meas);

/* The drive table: number of kinds; of kind i: its name (NULL if out of range), its fj_drive_output, whether it
 * tracks tau_d, whether it has sliding surfaces, the C type of its params (NULL: none), its single-precision twin
 * (NULL: none); the kind of a name (-1 if unknown). */
int fj_drive_count(void);
const char *fj_drive_name(int kind);
int fj_drive_output_of(int kind);
int fj_drive_tracks_tau(int kind);
int fj_drive_sliding(int kind);
const char *fj_drive_params_type(int kind);
const char *fj_drive_twin(int kind);
int fj_drive_find(const char *name);

/* ------------------------------------------------------------------ building blocks (for tests and users) */
/* Evaluate a reference at time t (FJ_REF_EXTERNAL: zero; the engine reads fj_data.ref_ext). */
void fj_ref_eval(const fj_ref *r, double t, fjc_ref *out);

/* ABI check for the Python loader: sizeof of the public structs (0 fj_model, 1 fj_data, 2 fjc_meas, 3 fjc_out,
 * 4 fj_drive, 5 fj_ref, 6 fj_plant, 7 fj_sensing, 8 fj_inverter, 9 fj_cmd, 10 fj_batch of fj_batch.h); -1
 * otherwise. */
int64_t fj_sizeof(int which);
/* The library's version, the same string as the Python package's __version__ (the loader checks they agree). */
const char *fj_version(void);

#endif
