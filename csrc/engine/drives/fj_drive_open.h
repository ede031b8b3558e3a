/* The parameters of the open-loop drive kinds (fj_drive_open.c, fj_drive_open_pwm.c): what a test bench applies
 * to a motor without a controller. cffi rules as in fj.h. */
#ifndef FJ_DRIVE_OPEN_H
#define FJ_DRIVE_OPEN_H

#include <stdint.h>

/* open_switch, open_dq: a table, rows i = (t_i, v0, v1, v2), times ascending:
 * open_switch: v = s1 s2 s3 held from t_i; open_dq: v0 = u_d, v1 = u_q linearly interpolated (v2 unused) */
typedef struct {
    const double *table;  /* n_table x 4 values, owned by the caller */
    int64_t n_table;
} fj_open_params;

/* open_pwm: a constant dq voltage command, modulated at the measured rotor angle of each update instant, or constant
 * leg duties (modulation FJC_MOD_DUTY) */
typedef struct {
    double u_d, u_q;                  /* [V] */
    double duty_a, duty_b, duty_c;    /* FJC_MOD_DUTY: leg duties in [0, 1] */
    int modulation;                   /* fjc_modulation: 0 sine, 1 svpwm, 2 duty */
    int dt_comp;                      /* 1: dead-time compensation of the duties (fjc_deadtime_comp) */
} fj_open_pwm_params;

#endif
