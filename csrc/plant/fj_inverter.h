/* The inverter of one joint: a two-level three-phase bridge on a DC link U_dc = 2 U0 (docs/model.md §5,
 * docs/drives.md §1-3). One struct per joint owns everything of the physical object: the bus voltage, the carrier of
 * a PWM bridge, the dead time of its legs and the loss model of its devices. Its kinds turn the command of the
 * joint's drive (switch states, dq voltages or leg duties) into the voltages applied over a sample, the switch
 * transitions and the loss energy (fj_inverter_impl.h: the per-sample functions; fj_inverter.c: validation,
 * timing, reset). cffi rules as in fj.h.
 *
 * Loss model (every kind): each leg conducts its phase current i_k through one device at a time (switch or diode,
 * the same model):
 *   conduction   P_c = sum_k (V_0 + r_on |i_k|) |i_k|
 *   switching    E = E_sw (U_dc / U_ref) (|i_k| / I_ref) per transition of leg k.
 * All zero (the default of a zeroed struct): no losses. */
#ifndef FJ_INVERTER_H
#define FJ_INVERTER_H

#include <stdint.h>
#include "fj_base.h"

/* What a drive commands its inverter with (the drive table's output kind). */
typedef enum {
    FJ_OUT_SWITCH = 0,  /* phase switch states s_k in {-1, +1}, held over the sample */
    FJ_OUT_DQ = 1,      /* dq voltages, held over the sample (the averaged bridge clips them to its hexagon) */
    FJ_OUT_DUTY = 2     /* leg duty cycles on the PWM carrier, taken at the carrier's update instants */
} fj_drive_output;

/* The inverter model. FJ_INV_AUTO (0, a zeroed struct) takes the model the drive's output needs: switched for
 * switch states, averaged for dq voltages, PWM with exact switching instants for duties. */
typedef enum {
    FJ_INV_AUTO = 0,
    FJ_INV_SWITCHED = 1,      /* u_k = s_k U0 held over the sample */
    FJ_INV_AVERAGED = 2,      /* the dq command held, clipped radially to the hexagon of circumradius (4/3) U0 */
    FJ_INV_PWM = 3,           /* a centre-aligned carrier with the exact switching instants inside the sample */
    FJ_INV_PWM_AVERAGED = 4   /* the same carrier, each leg's mean voltage over the sample held */
} fj_inverter_kind;

/* What the inverter's over-current protection does when a phase current passes its rated peak i_peak
 * (docs/task.md §4). The decision is the inverter's own, on the true phase currents at each sample t_k:
 * max_k |i_k(t_k)| > i_peak. A blocked sample applies the zero vector (all three lower switches on, u_dq = 0:
 * zero-voltage braking, the motor's back-EMF drives its current through R and L only) in every inverter kind. */
typedef enum {
    FJ_PROTECT_TRIP = 0,   /* latch: from the first sample over i_peak on, the zero vector for the rest of the run */
    FJ_PROTECT_CLAMP = 1,  /* cycle by cycle: each sample over i_peak applies the zero vector, the drive resumes
                            * below it */
    FJ_PROTECT_OFF = 2     /* monitor only: the samples over i_peak are counted, nothing is blocked */
} fj_protection;

/* Device loss model (see above). */
typedef struct {
    double V0;     /* device threshold voltage [V], >= 0 */
    double r_on;   /* device on-state resistance [ohm], >= 0 */
    double E_sw;   /* switching energy per transition (turn-on + turn-off share) at U_ref, I_ref [J], >= 0 */
    double U_ref;  /* DC-link voltage of E_sw [V], > 0 when E_sw > 0 */
    double I_ref;  /* current of E_sw [A], > 0 when E_sw > 0 */
} fj_inverter_loss;

/* One joint's inverter: what the user sets. */
typedef struct {
    int kind;              /* fj_inverter_kind */
    double U0;             /* each phase terminal is switched to -U0 or +U0 [V], > 0 */
    double f_pwm;          /* PWM kinds: carrier frequency [Hz]; 1/f_pwm a whole number of samples (even when exact) */
    int updates;           /* PWM kinds: duty loads per carrier period, 1 (at its start) or 2 (start and middle) */
    double dead_time;      /* PWM kinds: dead time per leg [s], 0 <= t_d < 1/(2 f_pwm); 0 for the others */
    fj_inverter_loss loss; /* device losses */
    double i_peak;         /* rated peak phase current [A] (amplitude), >= 0; 0: no rating, no protection */
    int protection;        /* fj_protection, used when i_peak > 0 */
} fj_inverter;

/* Derived by fj_inverter_init. */
typedef struct {
    int kind;              /* the resolved fj_inverter_kind (never FJ_INV_AUTO) */
    int loss_on;           /* some loss parameter != 0 */
    double U_dc;           /* 2 U0 [V] */
    int64_t n_c;           /* PWM kinds: samples per carrier period */
    int64_t n_u;           /* PWM kinds: samples per update period (n_c / updates) */
    int updates;           /* PWM kinds: duty loads per carrier period */
    double T_c;            /* PWM kinds: carrier period [s] */
    double T_u;            /* the period at which the drive's command is taken: T_u = T_c / updates (PWM kinds),
                            * else the engine's sample period [s] */
    double half;           /* PWM kinds: T_c / 2 [s] */
    double dt_fpwm;        /* PWM kinds: dead time x f_pwm, the mean duty a dead time removes [-] */
    int guard;             /* i_peak > 0: the phase currents are checked against it every sample */
} fj_inverter_coeffs;

/* The state of one joint's inverter (set by fj_inverter_reset, advanced by the engine every sample). */
typedef struct {
    int8_t s[3];           /* switched: the switch states held now; PWM: the leg states at the sample's start */
    int8_t sign_i[3];      /* PWM: phase current signs at the start of this sample */
    int8_t leg[3];         /* PWM exact: leg states at the end of the last sample */
    int leg_valid;         /* PWM exact: leg[] holds a state (0 before the first sample) */
    double duty_next[3];   /* PWM: the duties taken at the last update instant, loaded at the next one */
    double duty[3];        /* PWM: applied in the half carrier period in progress */
    double duty_prev[3];   /* PWM: applied in the previous half period (the dead time looks back t_d) */
    double cos_e, sin_e;   /* PWM exact: the true angle at t_k (the Park transform of every piece) */
    int n_bp;              /* PWM exact: this sample's switching instants after t_k [s] */
    double bp[16];
    double v[3];           /* PWM: mean terminal voltages over the last sample [V] */
    double p_loss;         /* loss power of the last sample (conduction + switching) [W] */
    /* over-current protection (i_peak > 0) */
    double peak_i;         /* max over the samples of max_k |i_k| [A] */
    int64_t n_over;        /* samples with max_k |i_k| > i_peak */
    int64_t n_blocked;     /* samples at the zero vector by the protection (trip or clamp) */
    int tripped;           /* FJ_PROTECT_TRIP: the inverter tripped (latched) */
    int64_t trip_k;        /* the sample it tripped at (t = trip_k T_s), -1 if not */
    double trip_i;         /* max_k |i_k| at that sample [A] */
} fj_inverter_state;

/* What one sample of the inverter did (fj_inverter_sample), for the engine's accumulators. */
typedef struct {
    int n_tr;              /* leg transitions in this sample (all three legs) */
    int clipped;           /* averaged: the dq command was clipped to the hexagon */
    double e_loss;         /* loss energy of the sample (conduction + switching) [J] */
    double e_sw;           /* its switching part [J] */
} fj_inverter_out;

/* Validates inverter j for a drive of output kind `output` at the engine's sample period T_s, resolves its kind and
 * derives its timing (FJ_EARG with err naming "inverter[j].<field> (must be <range>)"). */
fj_status fj_inverter_init(const fj_inverter *p, int j, int output, double T_s, fj_inverter_coeffs *c,
                           fj_error *err);
/* The state before the first sample: switch states +1, duties 1/2 (the drive's reset may set its first duties with
 * fj_inverter_set_duties). */
void fj_inverter_reset(const fj_inverter_coeffs *c, fj_inverter_state *s);
/* PWM kinds: every duty register (next, current, previous) set to duty: the duties applied from t = 0. */
void fj_inverter_set_duties(fj_inverter_state *s, const double duty[3]);
/* The phase terminal voltages of the last sample [V] (the record's v_phase): s_k U0 (switched), the legs' means
 * (PWM), the phase voltages of the held dq command at the angle of t_k (averaged). */
void fj_inverter_terminal(const fj_inverter *p, const fj_inverter_coeffs *c, const fj_inverter_state *s,
                          double cos_e, double sin_e, double u_d, double u_q, double v[3]);

#endif
