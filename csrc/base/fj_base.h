/* flexjoint base layer (csrc/base/): the status codes, the error report and the shared size limits every layer of
 * the simulator uses. Below every other C layer; includes only <stdint.h>. cffi rules as in fj.h. */
#ifndef FJ_BASE_H
#define FJ_BASE_H

#include <stdint.h>

/* most joints a model may have (each has 8 state entries: fj_plant.h) */
#define FJ_MAX_JOINTS 12

/* the storage of one joint's drive slot [8-byte words]: its parameters, derived coefficients and state (fj.h:
 * fj_drive_params, fj_drive_coeffs, fj_drive_state; each drive kind checks at compile time that its structs fit; a
 * user controller's state struct lives in the state, FJ_DRIVE_STATE_WORDS - 2 words of it: fj_drive_user.h) */
#define FJ_DRIVE_PARAMS_WORDS 40
#define FJ_DRIVE_COEFFS_WORDS 32
#define FJ_DRIVE_STATE_WORDS 64

/* Status of a simulator call. FJ_OK and FJ_EARG coincide with the controller library's FJC_OK, FJC_EARG. */
typedef enum {
    FJ_OK = 0,
    FJ_EARG = 1,        /* invalid argument / parameter (see fj_error) */
    FJ_ENONFINITE = 2,  /* state became NaN or Inf: fj_data.fail_t / fail_x hold where */
    FJ_ESIZE = 3,       /* buffer too small or size mismatch */
    FJ_EKIND = 4,       /* unknown kind (drive, arm, inverter, reference, sensing) */
    FJ_EINIT = 5        /* the model was not initialised by a successful fj_model_init */
} fj_status;

/* The offending field after FJ_EARG / FJ_EKIND: "<field> (must be <range>)" and the value given. */
typedef struct {
    char field[96];
    double value;
} fj_error;

#endif
