/* The engine's side of a user controller (drive kinds c_switch, c_dq, c_duty of fj_drive_user.c; the controller's
 * side is csrc/ctrl/fjc_user.h; docs/your-controller.md). cffi rules as in fj.h.
 *
 * A user controller reaches the engine as a shared object compiled at run time from its file and a generated
 * wrapper (flexjoint.core.usercode). The wrapper exports one table, fj_user_entry, returned by its function
 * fj_user_entry_v1(); only fixed-width types cross between it and the engine, so that a float build of the
 * controller (-DFJC_SINGLE_PRECISION) plugs in the same way. The drive slot's params point to that table and to the
 * controller's params and coeffs structs (caller-owned memory, kept alive with the model); the controller's state
 * lives in the slot's state, in fj_data, and is reset by fj_data_reset like every drive's. */
#ifndef FJ_DRIVE_USER_H
#define FJ_DRIVE_USER_H

#include <stdint.h>
#include "fj_base.h"

/* the version of fj_user_entry; a shared object of another version is refused */
#define FJ_USER_ABI 1
/* the values of fj_user_entry.step's out[]: u_d, u_q, duty[3], sigma_d, sigma_q, i_q_ref, aux (fjc_user_out) */
#define FJ_USER_NOUT 9
/* the values of the env given to init: the fields of fjc_user_env in order */
#define FJ_USER_NENV 13

/* The table of one compiled controller (its generated wrapper's). */
typedef struct {
    int32_t abi;            /* FJ_USER_ABI */
    int32_t output;         /* fj_drive_output = fjc_user_output: FJ_OUT_SWITCH, FJ_OUT_DQ or FJ_OUT_DUTY */
    int32_t real_bytes;     /* sizeof(fjc_real) of the build: 8 (double) or 4 (float) */
    int32_t n_params;       /* fjc_real values in its params struct (all its fields, arrays flattened, in order) */
    int64_t coeffs_bytes;   /* sizeof its coeffs struct */
    int64_t state_bytes;    /* sizeof its state struct */
    const char *name;       /* its name: the prefix of its structs and functions */
    /* init: params (n_params values in the build's precision), coeffs (coeffs_bytes), env (FJ_USER_NENV doubles);
     * returns 0 when the controller's init accepted the params (FJC_OK) */
    int32_t (*init)(const void *params, void *coeffs, const double *env);
    /* reset: the state from the first measurement in0 (the 12 doubles of fjc_meas) */
    void (*reset)(const void *params, const void *coeffs, void *state, const double *in0);
    /* step: one update with the measurement in (12 doubles); out (FJ_USER_NOUT doubles) and sc (s[0..2], clipped) */
    void (*step)(const void *params, const void *coeffs, void *state, const double *in, double *out, int8_t *sc);
} fj_user_entry;

/* The params of a drive slot of kind c_switch, c_dq or c_duty (the kind of the controller's output). */
typedef struct {
    const fj_user_entry *entry;  /* the controller's table */
    const void *params;          /* its params struct (entry->n_params values of its precision), caller-owned */
    void *coeffs;                /* room for its coeffs struct (entry->coeffs_bytes, 8-byte aligned), caller-owned:
                                  * written by fj_model_init */
    double period;               /* its period [s]: a whole multiple of the drive's update period; 0: every update */
    /* derived by fj_model_init, do not set */
    int64_t every;               /* updates per controller step (period / T_u, >= 1) */
    double T_s;                  /* the controller's period every T_u [s] */
} fj_drive_user_params;

/* The state of such a slot (in fj_data.drive[j]). */
typedef struct {
    int64_t hold;                /* updates left during which the last output is held */
    int64_t calls;               /* controller steps since the reset */
    double user[FJ_DRIVE_STATE_WORDS - 2]; /* the controller's state struct */
} fj_drive_user_state;

#endif
