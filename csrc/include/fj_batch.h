/* flexjoint batched lanes (csrc/engine/fj_batch.c, csrc/engine/lanes/; docs/batch.md): up to FJ_BATCH_MAX runs of
 * models with the same structure stepped side by side on the vector units, each lane giving its run exactly the bits
 * fj_step gives it. cffi rules as in fj.h.
 *
 * A batch is a view over the caller's lanes: one initialised fj_model and one reset fj_data per lane, which stay
 * the caller's. Between fj_batch_step calls every lane's fj_data is the whole truth of its run, as after fj_step:
 * its state, time, accumulators, records (written into its own record buffer) and failure report; read it, reset
 * it (fj_batch_reset, or fj_data_reset and then fj_batch_reset with its bit set) or set its external references
 * (d->ref_ext, m->ref[j].kind = FJ_REF_EXTERNAL) as for a scalar run. fj_batch_init copies the lanes' parameters
 * into the batch, so a changed model parameter needs fj_batch_init again (the reference kinds and values excepted:
 * they are read at every step). */
#ifndef FJ_BATCH_H
#define FJ_BATCH_H

#include <stdint.h>
#include "fj.h"

#define FJ_BATCH_MAX 16
/* storage of the lanes' widened parameters and of the kernel's working state [8-byte words] (the build checks that
 * it suffices) */
#define FJ_BATCH_STORE_WORDS 64000
/* most entries of a structure key (fj_batch_key) */
#define FJ_BATCH_KEY_MAX 512

/* The instruction set the lanes run on (4 doubles per vector with AVX2, 8 with AVX-512, 2 otherwise). */
typedef enum {
    FJ_ISA_AUTO = 0,      /* the best this CPU has */
    FJ_ISA_PORTABLE = 1,  /* the compiler's baseline vectors (SSE2 on x86-64) */
    FJ_ISA_AVX2 = 2,
    FJ_ISA_AVX512 = 3     /* AVX-512 F, DQ, BW, VL */
} fj_isa;

typedef struct {
    int n_lanes;                   /* 1 .. FJ_BATCH_MAX */
    int isa;                       /* fj_isa the lanes run on (set by fj_batch_init) */
    int width;                     /* lanes per vector of that instruction set */
    fj_model *m[FJ_BATCH_MAX];     /* lane l's model (the caller's; read only) */
    fj_data *d[FJ_BATCH_MAX];      /* lane l's data (the caller's) */
    int status[FJ_BATCH_MAX];      /* lane l after the last fj_batch_step: FJ_OK, or FJ_ENONFINITE (it stopped at
                                    * d[l]->fail_t with the report fj_step gives; it is not stepped again until
                                    * fj_batch_reset) */
    fj_error err;                  /* the offending lane and field after FJ_EARG / FJ_EINIT of fj_batch_step or
                                    * fj_batch_reset */
    int magic;                     /* FJ_MAGIC after a successful fj_batch_init */
    double store[FJ_BATCH_STORE_WORDS]; /* the lanes' parameters, widened, and the kernel's working state (internal):
                                         * one thread at a time may step a batch */
} fj_batch;

/* Can model m run in a lane? 1 if so; 0 with why->field naming the reason (e.g. "inverter[0].kind = pwm: exact
 * switching instants split each sample at the lane's own instants; runs scalar"). @pre fj_model_init(m). */
int fj_batch_supports(const fj_model *m, fj_error *why);
/* The structure of model m as integers (joint count, arm kind and its dynamics path, substeps, the outer loop's kind
 * and update period, per joint the drive, inverter and sensing kinds, ...): models whose keys are equal can share a
 * batch. Writes at most n_key entries and
 * returns how many it wrote (-1 if n_key is too small). @pre fj_model_init(m). */
int fj_batch_key(const fj_model *m, int64_t *key, int n_key);
/* The lanes: n_lanes models (each through fj_model_init, all supported and with equal keys) and their data (each
 * through fj_data_reset). isa: an fj_isa (FJ_ISA_AUTO: the best the CPU has; another that the CPU lacks is refused).
 * FJ_EARG / FJ_EKIND / FJ_EINIT with err naming the lane and the field. */
fj_status fj_batch_init(fj_batch *b, fj_model *const *m, fj_data *const *d, int n_lanes, int isa, fj_error *err);
/* Advance every lane whose status is FJ_OK by n_samples samples (fj_step's stages, lane by lane the same bits).
 * A lane whose state, reference, measurement or drive output becomes non-finite stops there with fj_step's report
 * in its data and status FJ_ENONFINITE; the others go on. Returns FJ_OK if every lane's status is FJ_OK after the
 * call, FJ_ENONFINITE if some lane's is not (see status), FJ_EARG / FJ_EINIT for a changed model or data (b->err
 * names it; no lane is stepped then). */
fj_status fj_batch_step(fj_batch *b, int64_t n_samples);
/* Reset the lanes whose bit is set in mask (bit l: lane l) to their initial states: x0 holds n_lanes rows of nx0
 * values (row l: lane l's 6 n initial state; NULL: each lane's data is reset already, by fj_data_reset, and only its
 * status is cleared). */
fj_status fj_batch_reset(fj_batch *b, uint32_t mask, const double *x0, int nx0);
/* The instruction set FJ_ISA_AUTO picks on this CPU; the lanes per vector of an instruction set (0 if unknown). */
int fj_batch_isa_best(void);
int fj_batch_width(int isa);
/* The fields of the structs a lane reads, by struct (0 fj_model, 1 fj_data, 2 fj_plant, 3 fj_joint, 4 fj_inverter,
 * 5 fj_arm, 6 fj_sensing, 7 fj_accum; NULL beyond): a comma-separated list that tests/test_batch.py compares with
 * the header, so that a field added to fj_step's structs is refused or followed by the lanes (docs/batch.md §5). */
const char *fj_batch_known_fields(int which);

#endif
