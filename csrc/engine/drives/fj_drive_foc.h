/* The parameters of drive kind "foc" (fj_drive_foc.c): field-oriented control with PI current loops on the joint's
 * PWM inverter, i_q* from an outer torque loop (docs/drives.md §4). cffi rules as in fj.h. */
#ifndef FJ_DRIVE_FOC_H
#define FJ_DRIVE_FOC_H

#include "fjc_pd.h"
#include "fjc_sme.h"
#include "fjc_foc.h"

/* the outer loop choosing i_q* (i_d* = 0) */
typedef enum {
    FJ_FOC_OUTER_PD = 0,   /* the PD torque law of the pd drive (its i_q*) */
    FJ_FOC_OUTER_SME = 1,  /* the SME torque law of the sme drive (its i_q*) */
    FJ_FOC_OUTER_FF = 2    /* i_q* = tau_d / (gamma k_t): the inner loop alone, for tests */
} fj_foc_outer;

typedef struct {
    int outer;               /* fj_foc_outer */
    int modulation;          /* fjc_modulation: 0 sine, 1 svpwm */
    int dt_comp;             /* 1: dead-time compensation of the duties (fjc_deadtime_comp) */
    int torque_ff;           /* 1 (outer = PD only): i_q* = tau_d / (gamma k_t) + the PD law's, clipped to +-pd.i_max:
                              * the torque feed-forward a PD torque loop needs to hold a torque without error */
    fjc_pd_params pd;        /* outer = PD (T_s set to the update period) */
    fjc_sme_params sme;      /* outer = SME (T_s set to the update period) */
    fjc_foc_params foc;      /* the current loop (T_s set to the update period; u_lim <= 0: the linear range) */
} fj_foc_drive_params;

#endif
