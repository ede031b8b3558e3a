/* flexjoint environment I/O (csrc/engine/fj_env.c; docs/envs.md §6): the glue between a learning agent and a set of
 * runs, one call per step for every run. It computes no physics and no control law: it writes each run's action
 * where the engine reads a command (an external drive's command, an external reference), advances the runs
 * (fj_step, or fj_batch_step for the runs that are lanes of a batch), and reads what the engine left in each run's
 * fj_data and fj_sense_now's measurement into channels: the observation, a reward (weighted errors of channels) and
 * the episode's end (a channel outside its limits, the run diverged, or its step count at the limit). The reference
 * the agent tracks comes from a small seeded generator per run. cffi rules as in fj.h. */
#ifndef FJ_ENV_H
#define FJ_ENV_H

#include <stdint.h>
#include "fj.h"
#include "fj_batch.h"

#define FJ_ENV_MAX_ACT 12   /* FJ_MAX_JOINTS: a residual torque per joint */
#define FJ_ENV_MAX_CHAN 128
#define FJ_ENV_MAX_TERMS 40
#define FJ_ENV_MAX_LIMITS 48
#define FJ_ENV_MAX_REF 4

/* What an action element sets: value = offset + scale * a (+ the reference column ref_col's value, if >= 0), a the
 * element in [-1, 1]. The external drive's command is its slot's state (fj_drive_external.h). */
typedef enum {
    FJ_ENV_ACT_U_D = 0,   /* external_dq drive of joint j: u_d [V] */
    FJ_ENV_ACT_U_Q = 1,   /* external_dq drive of joint j: u_q [V] */
    FJ_ENV_ACT_DUTY = 2,  /* external_duty drive of joint j: duty[index] (clipped into [0, 1]) */
    FJ_ENV_ACT_TAU_D = 3, /* joint j's external reference (m->ref[j].kind = FJ_REF_EXTERNAL): tau_d [N m], its
                           * derivatives 0 */
    FJ_ENV_ACT_RESIDUAL = 4 /* the outer loop's residual of joint j (d->outer.tau_res[j], fj_task.h) [N m]: added to
                             * its tau_d at each update (a model with an outer loop) */
} fj_env_act_kind;

typedef struct {
    int kind;          /* fj_env_act_kind */
    int j;             /* joint */
    int index;         /* FJ_ENV_ACT_DUTY: the leg 0 .. 2 */
    int ref_col;       /* -1, or a reference column added to the value (a residual on the reference) */
    double scale, offset;
} fj_env_act;

/* Where a channel's value comes from. Channels are computed in order; a channel may use earlier ones (a, b). */
typedef enum {
    FJ_ENV_SRC_DATA = 0,   /* the double at byte offset `at` of the run's fj_data (state x, applied u_d, u_q, ...) */
    FJ_ENV_SRC_MEAS = 1,   /* the double at byte offset `at` of joint j's fjc_meas: what its drive sees at the next
                            * sample (fj_sense_now) */
    FJ_ENV_SRC_REF = 2,    /* the reference column `at` (the observation: the next step's; the reward and the
                            * limits: this step's) */
    FJ_ENV_SRC_ACT = 3,    /* the last action's element `at`, as applied (in [-1, 1]) */
    FJ_ENV_SRC_NORM2 = 4,  /* sqrt(c_a^2 + c_b^2) */
    FJ_ENV_SRC_DIFF = 5,   /* c_a - c_b */
    FJ_ENV_SRC_RATE = 6,   /* (c_a - c_a at the step's start) / T_step: a DATA channel's mean rate over the step (an
                            * energy's: a power; 0 in the observation of a reset) */
    FJ_ENV_SRC_MOTION = 7  /* the outer loop's motion of joint j at the run's time d->k T_s (fj_outer_motion): `at`
                            * 0 q_d [rad], 1 q_dot_d [rad/s], 2 q_ddot_d [rad/s^2] (a model with an outer loop) */
} fj_env_src;

typedef struct {
    int src;           /* fj_env_src */
    int j;             /* joint (MEAS, MOTION) */
    int64_t at;        /* byte offset (DATA, MEAS), column (REF, ACT), derivative (MOTION) */
    int a, b;          /* earlier channels (NORM2, DIFF, RATE) */
    double lo, hi;     /* the channel's bounds: an observation value is clipped into them (counted) */
} fj_env_chan;

/* A reward term, c_b = 0 when b < 0: kind FJ_ENV_TERM_ABS gives w |c_a - c_b|, kind FJ_ENV_TERM_SQ the square
 * w (c_a - c_b)^2. */
typedef enum { FJ_ENV_TERM_ABS = 0, FJ_ENV_TERM_SQ = 1 } fj_env_term_kind;
typedef struct {
    int kind;
    int a, b;
    double w;
} fj_env_term;

/* A limit: the episode terminates when channel c leaves [lo, hi] (NaN too). */
typedef struct {
    int c;
    double lo, hi;
} fj_env_limit;

/* A reference column's generator, advanced once per step, every value within [lo, hi]:
 *   CONST  a level drawn uniformly in [lo, hi] at reset, held;
 *   STEPS  a new level uniform in [lo, hi] every h steps, h uniform in [h_lo, h_hi] (drawn anew each time);
 *   OU     r <- mu + a (r - mu) + b xi, xi ~ N(0, 1), mu = (lo + hi) / 2, started uniformly in [lo, hi], clipped.
 * Column values are drawn from a splitmix64 stream seeded by the run's seed (the same seed, the same values). */
typedef enum { FJ_ENV_REF_CONST = 0, FJ_ENV_REF_STEPS = 1, FJ_ENV_REF_OU = 2 } fj_env_ref_kind;
typedef struct {
    int kind;
    double lo, hi, a, b;
    int64_t h_lo, h_hi;
} fj_env_ref;

typedef struct {
    int n_act, n_chan, n_obs, n_terms, n_limits, n_ref;
    fj_env_act act[FJ_ENV_MAX_ACT];
    fj_env_chan chan[FJ_ENV_MAX_CHAN];    /* the observation is chan[0 .. n_obs - 1] */
    fj_env_term term[FJ_ENV_MAX_TERMS];
    fj_env_limit limit[FJ_ENV_MAX_LIMITS];
    fj_env_ref ref[FJ_ENV_MAX_REF];
    int64_t samples;        /* engine samples per step, >= 1 */
    int64_t max_steps;      /* an episode is truncated after this many steps (0: never) */
    double T_step;          /* samples T_s [s] (RATE channels), > 0 */
    double r_end;           /* added to the reward of the step that terminates the episode */
    int clip;               /* 1: an action element outside [-1, 1] is clipped (counted); 0: refused */
} fj_env_spec;

/* fj_env_run.done */
typedef enum { FJ_ENV_RUNNING = 0, FJ_ENV_TERMINATED = 1, FJ_ENV_TRUNCATED = 2 } fj_env_done;
/* fj_env_run.why after a termination: the limit's index, or */
#define FJ_ENV_DIVERGED -2

/* One run: the caller's model and data, and what the glue keeps of its episode. */
typedef struct {
    fj_model *m;
    fj_data *d;
    const double *x0;        /* its initial state (6 n values) for fj_env_reset */
    fj_batch *b;             /* the batch it is lane `lane` of, or NULL: stepped by fj_step */
    int lane;
    uint64_t seed;           /* the reference generators' seed, read at each reset (the caller sets it per episode) */
    /* the episode (written by fj_env_reset and fj_env_step) */
    int ready;               /* 1 after fj_env_reset (it checks the run against the spec) */
    int64_t steps;
    int done;                /* fj_env_done */
    int why;                 /* after a termination: the limit, or FJ_ENV_DIVERGED; -1 otherwise */
    int64_t n_act_clipped;   /* action elements clipped into [-1, 1] this episode */
    int64_t n_obs_clipped;   /* observation values clipped into their bounds this episode */
    double ret;              /* the sum of this episode's rewards */
    double act[FJ_ENV_MAX_ACT];      /* the last action, as applied */
    double chan[FJ_ENV_MAX_CHAN];    /* the channels after the last step (unclipped) */
    double start[FJ_ENV_MAX_CHAN];   /* RATE: the channel values at the step's start */
    double ref[FJ_ENV_MAX_REF];      /* the reference of the next step */
    int64_t ref_hold[FJ_ENV_MAX_REF];
    uint64_t rng;                    /* the generators' splitmix64 state */
} fj_env_run;

/* What fj_env_step or fj_env_reset refused (FJ_EARG): which run, which action element, the value. */
typedef enum {
    FJ_ENV_E_NONE = 0,
    FJ_ENV_E_ACT_NONFINITE = 1,   /* an action element is NaN or infinite */
    FJ_ENV_E_ACT_RANGE = 2,       /* an action element is outside [-1, 1] (spec.clip = 0) */
    FJ_ENV_E_ENDED = 3,           /* the run's episode ended: reset it before stepping it */
    FJ_ENV_E_SPEC = 4,            /* the spec or a run is invalid (err names the field) */
    FJ_ENV_E_ENGINE = 5,          /* the engine refused a run (err) */
    FJ_ENV_E_NOT_READY = 6        /* the run was never reset */
} fj_env_err;

typedef struct {
    int n_runs;
    fj_env_run *run;         /* n_runs runs (the caller's array) */
    int n_batches;
    fj_batch *const *batch;  /* the batches some runs are lanes of (each through fj_batch_init with those runs) */
    int n_ended;             /* runs whose episode ended in the last fj_env_step (terminated or truncated) */
    int e;                   /* fj_env_err of the last refused call */
    int e_run, e_index;
    double e_value;
    fj_error err;
} fj_env_set;

/* Check the spec (FJ_EARG with err naming the field, the allowed range and the value). */
fj_status fj_env_check(const fj_env_spec *s, fj_error *err);
/* Reset the runs whose mask byte is nonzero (NULL: all): fj_data_reset from x0 (a lane's status cleared), the
 * reference generators seeded from run.seed, the episode's counters zeroed; writes their observations (n_obs values
 * per run, row r of obs; the other rows are left as they are). */
fj_status fj_env_reset(const fj_env_spec *s, fj_env_set *e, const uint8_t *mask, double *obs);
/* One step of every run: act holds n_act values per run (row r: run r). Runs whose `reset` byte is nonzero (NULL:
 * none) are reset instead (their action is not read): their observation is the reset one, reward 0, term and trunc
 * 0. Every other run must be running (else FJ_EARG, FJ_ENV_E_ENDED) and its action finite (and in [-1, 1] unless
 * the spec clips); nothing is changed when a run or an action is refused. Writes each stepped run's observation
 * (row r of obs; a diverged run's row keeps its last observation), reward, and term / trunc bytes. */
fj_status fj_env_step(const fj_env_spec *s, fj_env_set *e, const double *act, const uint8_t *reset, double *obs,
                      double *rew, uint8_t *term, uint8_t *trunc);
/* The reference generators of one run, advanced `steps` times from its seed, without a model: the values row by row
 * (steps rows of n_ref values; row 0 the first step's) for tests and plots. */
void fj_env_ref_preview(const fj_env_spec *s, uint64_t seed, int64_t steps, double *out);
/* sizeof of the structs above (0 fj_env_spec, 1 fj_env_run, 2 fj_env_set); -1 otherwise: the loader's ABI check. */
int64_t fj_env_sizeof(int which);

#endif
