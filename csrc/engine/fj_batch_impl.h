/* Internal declarations of the batched lanes (docs/batch.md): the parameters of one lane as the lanes read them, the
 * lane kernels of each instruction set, and the failure reports of fj_step they share. */
#ifndef FJ_BATCH_IMPL_H
#define FJ_BATCH_IMPL_H
#include "fj_engine_impl.h"
#include "fj_batch.h"

/* The parameters of one lane, gathered from its model by fj_batch_init. The batch keeps them widened: every 8-byte
 * word of this struct becomes one vector of the lanes of a group (lane l's word in element l), so that a lane unit
 * reads the struct of its vector width (fj_batch_params_lanes, csrc/engine/lanes/fj_lanes_model_impl.h) whose
 * fields have the same names. Integer fields that are part of the structure (equal in every lane) are read from lane
 * 0's copy, which the widening puts at the start of the word's vector. */
typedef struct {
    fj_plant plant;
    fj_drive_params drive_p[FJ_MAX_JOINTS];
    fj_drive_coeffs drive_c[FJ_MAX_JOINTS];
    fj_inverter_coeffs inv_c[FJ_MAX_JOINTS];
    double T_s;
    double t_steady;
    double band_d[FJ_MAX_JOINTS];
    double band_q[FJ_MAX_JOINTS];
    int64_t loss_on[FJ_MAX_JOINTS]; /* -1 where the inverter's losses are on (a lane mask), 0 elsewhere */
    int64_t record_every;
} fj_batch_params;

FJ_STATIC_ASSERT(sizeof(fj_batch_params) % 8 == 0, fj_batch_params_words);
/* The batch's storage: the lanes' widened parameters (group by group), then the lane kernel's working state; both
 * 64-byte aligned. */
#define FJ_BATCH_PARAMS_BYTES (((size_t)FJ_BATCH_MAX * sizeof(fj_batch_params) + 63u) & ~(size_t)63u)
#define FJ_BATCH_SCRATCH_BYTES (FJ_BATCH_STORE_WORDS * sizeof(double) - 64u - FJ_BATCH_PARAMS_BYTES)
FJ_STATIC_ASSERT(FJ_BATCH_STORE_WORDS * sizeof(double) > FJ_BATCH_PARAMS_BYTES + 64u, fj_batch_store_fits);

static inline char *fj_batch_store_base(fj_batch *b) {
    return (char *)(((uintptr_t)b->store + 63u) & ~(uintptr_t)63u);
}
/* the widened parameters of group g (lanes g W .. g W + W - 1) of a batch of width W */
static inline double *fj_batch_group_params(fj_batch *b, int g) {
    return (double *)(void *)fj_batch_store_base(b) +
           (size_t)g * (size_t)b->width * (sizeof(fj_batch_params) / sizeof(double));
}
/* the lane kernel's working state (FJ_BATCH_SCRATCH_BYTES) */
static inline void *fj_batch_scratch(fj_batch *b) { return fj_batch_store_base(b) + FJ_BATCH_PARAMS_BYTES; }

/* The lane kernels, one per instruction set (csrc/engine/lanes/fj_batch_lanes.c compiled once per set): advance
 * every lane of b whose status is FJ_OK by n_samples samples. */
fj_status fj_batch_run_portable(fj_batch *b, int64_t n_samples);
fj_status fj_batch_run_avx2(fj_batch *b, int64_t n_samples);
fj_status fj_batch_run_avx512(fj_batch *b, int64_t n_samples);

/* The thermal stage's part in lanes (docs/batch.md §3): lane l's plant coefficients in its group's widened
 * parameters set at the temperatures its data holds (d->th: R(T_w), k_t(T_m)), the fields fj_plant_coeffs_thermal
 * sets, of each joint with a network. fj_batch_step calls it at the start of a call, the kernel after each sample. */
void fj_batch_lane_thermal(fj_batch *b, int l);

/* fj_step's failure reports (fj_step.c), shared with the lanes so that a lane stops with the report its scalar run
 * gives: the state went non-finite (x_last at t_k, x_bad at t_k + T_s), or the reference, measurement or drive
 * output of sample k did (ref: each joint's reference of that sample). */
fj_status fj_diverged(const fj_model *m, fj_data *d, const double *x_last, const double *x_bad);
fj_status fj_diverged_inputs(const fj_model *m, fj_data *d, const double *x, const fjc_ref *const *ref);
/* fj_step's motion column of the record rows under an outer loop (fj_step_cold.c): the q_ref of rows row0 ..
 * rec_count - 1, written from sample k0 on */
void fj_record_motion(const fj_model *m, fj_data *d, int64_t k0, int64_t row0);

#endif
