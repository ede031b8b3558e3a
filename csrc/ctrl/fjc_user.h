/* The user-controller interface (docs/your-controller.md): the one header a controller written outside flexjoint
 * includes, so that the simulator runs it as a joint's drive (scenario: {type = "c", source = "my_ctrl.c",
 * params = {...}}) and the very same file builds for a microcontroller (flexjoint embedded --controller my_ctrl.c).
 *
 * A controller is one C99 file that includes this header and defines, for a name of its choice (here "pi"):
 *
 *   typedef struct { fjc_real k_p, k_i; ... } pi_params;  what the scenario sets: fjc_real fields only (scalars or
 *                                                          fixed-size arrays), every one of them by name;
 *   typedef struct { ... } pi_coeffs;                      what pi_init derives from the params, once per run;
 *   typedef struct { ... } pi_state;                       what pi_reset sets and pi_step changes (at most
 *                                                          FJC_USER_STATE_MAX bytes, fields of at most 8-byte
 *                                                          alignment);
 *   fjc_status pi_init(const pi_params *p, pi_coeffs *c, const fjc_user_env *env);
 *                     validate p (FJC_EARG rejects them) and derive c; env: the period and the joint's data
 *   void pi_reset(const pi_params *p, const pi_coeffs *c, pi_state *s, const fjc_meas *in0);
 *                     the state at t = 0, from the first measurement
 *   void pi_step(const pi_params *p, const pi_coeffs *c, pi_state *s, const fjc_meas *in, fjc_user_out *out);
 *                     one update: the measurement of this sample in, the command of the output kind out
 *
 * and, after them, the line
 *
 *   FJC_USER_CONTROLLER(pi, FJC_USER_DQ);
 *
 * which names it, gives its output kind (FJC_USER_SWITCH, FJC_USER_DQ or FJC_USER_DUTY) and has the compiler
 * check the six definitions against the signatures above.
 *
 * Rules, as for the library's own controllers (docs/controllers.md §6): fjc_real and FJC_R() literals and the FJC_
 * math macros throughout (the file is also compiled with -DFJC_SINGLE_PRECISION, where fjc_real is float, for an MCU
 * with a single-precision FPU); no allocation, no clock, no I/O, no static or global variables (every joint that
 * runs the file, and every run of the process, shares the same object code); the library's functions
 * (fjc_switching_law, fjc_modulate, ...) may be called. The step sees the measurement of the sensing layer
 * (fjc_meas: the joint torque and its rates, the dq currents, the electrical angle with its cos and sin, the
 * reference tau_d and its three derivatives) exactly as the built-in drives do. It runs at every update of its drive
 * (every sample; on a PWM inverter at the carrier's update instants), or at every k-th one when the scenario gives
 * it a period of k updates: the engine holds its last output in between.
 *
 * This header is for C compilers only (its macros and inline helpers are not for the Python loader, which reads the
 * engine's side of the interface in csrc/engine/drives/fj_drive_user.h). */
#ifndef FJC_USER_H
#define FJC_USER_H

#include "fjc.h"
#include "fjc_math_impl.h"
#include "fjc_transform_impl.h"

/* the largest state struct the simulator's drive slot holds [bytes] (fj_drive_user_state in fj_drive_user.h) */
#define FJC_USER_STATE_MAX 496

/* What the controller commands its inverter with (the values of the simulator's fj_drive_output). */
typedef enum {
    FJC_USER_SWITCH = 0, /* the three phase switch states out->s[k] in {-1, +1}, held over the sample */
    FJC_USER_DQ = 1,     /* the dq voltages out->u_d, out->u_q, held over the sample (the averaged inverter clips
                          * them to its hexagon |u| <= (4/3) U0) */
    FJC_USER_DUTY = 2    /* the leg duties out->duty[k] in [0, 1] on the PWM carrier, taken at its update instants */
} fjc_user_output;

/* What init learns about its joint (the firmware's configuration): fixed for the run. */
typedef struct {
    fjc_real T_s;      /* the controller's period: its drive's update period T_u times the scenario's period in
                        * updates [s] */
    fjc_real T_u;      /* the drive's update period: the sample period, or a PWM inverter's 1/(updates f_pwm) [s] */
    fjc_real U0;       /* the bus: each phase terminal at +U0 or -U0 [V] */
    fjc_real u_max;    /* (4/3) U0, the dq voltage of an active switching vector [V] */
    fjc_real f_pwm;    /* the inverter's PWM carrier frequency [Hz] (used by PWM inverters only) */
    fjc_real R;        /* the motor's stator resistance [ohm] */
    fjc_real L;        /* its stator inductance L_d = L_q [H] */
    fjc_real lambda0;  /* its permanent-magnet flux linkage [Wb] */
    fjc_real P;        /* its pole pairs [-] */
    fjc_real k_t;      /* its torque constant (3/2) P lambda0 [N m/A] */
    fjc_real k;        /* the joint's stiffness [N m/rad] */
    fjc_real J;        /* the motor and gear inertia reflected to the link side [kg m^2] */
    fjc_real gamma;    /* the gear ratio [-] */
} fjc_user_env;

/* What step writes. Fields of other output kinds are ignored; a field step does not write is 0 (the struct is
 * zeroed before every step). sigma_d, sigma_q, i_q_ref and aux are diagnostics: recorded (variables sigma_d,
 * sigma_q, i_q_ref, aux of a run's results), not acting on the plant. */
typedef struct {
    int8_t s[3];            /* FJC_USER_SWITCH: s_k = +1 connects phase k to +U0, -1 to -U0 */
    int8_t clipped;         /* the command was limited by the controller (counted in the run's n_dq_clipped) */
    fjc_real u_d, u_q;      /* FJC_USER_DQ: the dq voltage command [V] */
    fjc_real duty[3];       /* FJC_USER_DUTY: leg k on the +U0 rail for the fraction duty[k] of the carrier period */
    fjc_real sigma_d;       /* diagnostics, e.g. sliding surfaces or current errors */
    fjc_real sigma_q;
    fjc_real i_q_ref;       /* e.g. the q-current reference of an inner loop [A] */
    fjc_real aux;           /* anything else */
} fjc_user_out;

/* The phase currents i_k = i_d cos theta_k - i_q sin theta_k of the measurement (inverse Park, then inverse Clarke,
 * with its cos_e, sin_e): with phase-current sensing, the three readings less their common part. */
static inline void fjc_user_phase_currents(const fjc_meas *in, fjc_real i[3]) {
    fjc_real a, b;
    fjc_inv_park(in->cos_e, in->sin_e, in->i_d, in->i_q, &a, &b);
    fjc_inv_clarke(a, b, i);
}

/* The line after a controller's definitions, with a semicolon: its name, its output kind, and the compiler's check
 * of its definitions (a missing or mistyped one is an error pointing at this line). */
#define FJC_USER_CONTROLLER(name, output)                                                                          \
    enum { name##_output = (output) };                                                                             \
    typedef char name##_output_is_FJC_USER_SWITCH_DQ_or_DUTY[((output) >= 0 && (output) <= 2) ? 1 : -1];          \
    typedef char name##_state_fits_FJC_USER_STATE_MAX[(sizeof(name##_state) <= FJC_USER_STATE_MAX) ? 1 : -1];     \
    static inline void name##_has_the_signatures_of_fjc_user_h(void) {                                             \
        fjc_status (*init)(const name##_params *, name##_coeffs *, const fjc_user_env *) = name##_init;            \
        void (*reset)(const name##_params *, const name##_coeffs *, name##_state *, const fjc_meas *) =            \
            name##_reset;                                                                                          \
        void (*step)(const name##_params *, const name##_coeffs *, name##_state *, const fjc_meas *,               \
                     fjc_user_out *) = name##_step;                                                                \
        (void)init, (void)reset, (void)step;                                                                       \
    }                                                                                                              \
    typedef char name##_ends_with_FJC_USER_CONTROLLER

#endif
