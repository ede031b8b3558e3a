/* flexjoint controller library (csrc/ctrl/): the base types every controller uses.
 *
 * Freestanding C99: this library includes only <stdint.h>, <math.h> and its own headers, allocates nothing, reads
 * no clock, and compiles for a bare-metal MCU. fjc_real is double by default and float when compiled with
 * -DFJC_SINGLE_PRECISION; literals are written FJC_R(1.5) and math functions FJC_SIN(x), ... so that the float
 * build computes in float throughout (no implicit promotion to double). The float build's functions link as fjcf_*
 * (fjc_f32_names_impl.h), so both builds can live in one program.
 *
 * cffi rules (the Python front reads this header): plain C99 declarations; preprocessor lines limited to the
 * include guard, #include, integer #defines and the FJC_SINGLE_PRECISION conditional, which the loader evaluates
 * with FJC_SINGLE_PRECISION undefined. Function-like macros live in fjc_math_impl.h, which the loader does not read. */
#ifndef FJC_H
#define FJC_H

#include <stdint.h>

#ifdef FJC_SINGLE_PRECISION
#include "fjc_f32_names_impl.h"
typedef float fjc_real;
#else
typedef double fjc_real;
#endif

/* Status of a controller call. The values coincide with the simulator's fj_status (FJ_OK, FJ_EARG). */
typedef enum {
    FJC_OK = 0,
    FJC_EARG = 1  /* a parameter is outside its range */
} fjc_status;

/* Reference sample: tau_d and its first three derivatives [N m, N m/s, N m/s^2, N m/s^3]. */
typedef struct {
    fjc_real tau_d, tau_d_dot, tau_d_ddot, tau_d_dddot;
} fjc_ref;

/* What a joint controller receives at t_k: the joint torque and its rates, the dq currents, the electrical angle
 * theta_e with its cos/sin (the controllers need only these; the caller computes them once per sample), and the
 * reference. */
typedef struct {
    fjc_real tau, tau_dot, tau_ddot;  /* [N m], [N m/s], [N m/s^2] */
    fjc_real i_d, i_q;                /* [A] */
    fjc_real theta_e, cos_e, sin_e;   /* [rad], [-], [-] */
    fjc_ref ref;
} fjc_meas;

/* What a switching controller produces: the three phase switch states s_k in {-1, +1} (u_k = s_k U0) and
 * diagnostics. */
typedef struct {
    int8_t s[3];
    fjc_real sigma_d, sigma_q;  /* the sliding surfaces given to the switching law */
    fjc_real i_q_ref;           /* reference current of the inner loop (0 for DSMC) [A] */
    fjc_real aux;               /* controller specific: SME low-pass output w [N m/s^2]; 0 otherwise */
} fjc_out;

#endif
