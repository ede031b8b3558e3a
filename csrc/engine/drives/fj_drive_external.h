/* The command of an external drive (kinds external_switch, external_dq, external_duty of fj_drive_external.c): a
 * drive whose command the caller sets between fj_step calls, as it sets an FJ_REF_EXTERNAL reference. flexjoint's
 * Python controllers run through it (flexjoint.Simulator, docs/your-controller.md §6): before the samples at which
 * the controller steps, the caller reads the measurement with fj_sense_now, computes the command and writes it
 * here; the drive applies it at every update until it is written again. cffi rules as in fj.h. */
#ifndef FJ_DRIVE_EXTERNAL_H
#define FJ_DRIVE_EXTERNAL_H

#include <stdint.h>

/* The slot's state (fj_data.drive[j]), written by the caller; reset to the zero vector (s = +1, +1, +1), zero dq
 * voltages, duties of 1/2 and zero diagnostics by fj_data_reset. */
typedef struct {
    int8_t s[3];       /* external_switch: phase switch states, +1 or -1 */
    int8_t clipped;    /* the caller limited the command (counted in n_dq_clipped) */
    double u_d, u_q;   /* external_dq: dq voltages [V] */
    double duty[3];    /* external_duty: leg duties in [0, 1] */
    double sigma_d, sigma_q, i_q_ref, aux; /* diagnostics, recorded */
} fj_drive_external_state;

#endif
