/* flexjoint sensing layer (csrc/sense/): sensor models between the plant state and the controllers; the
 * differentiators they use are the controller library's (fjc_diff.h). The model holds one fj_sensing per joint,
 * the data one fj_sensor_state. cffi rules as in fj.h.
 *
 * The models and their parameters are described in docs/sensing.md. SI units throughout. */
#ifndef FJ_SENSE_H
#define FJ_SENSE_H

#include <stdint.h>
#include "fj_plant.h"
#include "fjc_diff.h"

typedef enum {
    FJ_SENSE_IDEAL = 0,  /* model.md §8: tau, tau_dot, tau_ddot exact from the plant state (fj_measure_ideal) */
    FJ_SENSE_MODEL = 1   /* the sensor models selected below */
} fj_sense_kind;

/* where the joint torque tau comes from */
typedef enum {
    FJ_TORQUE_IDEAL = 0,    /* tau = k (theta - q) exactly */
    FJ_TORQUE_SENSOR = 1,   /* torque sensor: Q_res(tau + bias + std n) */
    FJ_TORQUE_ENCODERS = 2  /* spring deflection from two encoders: k (Q(theta) - Q(q)) */
} fj_torque_source;

/* where i_d, i_q come from */
typedef enum {
    FJ_CURRENT_IDEAL = 0,  /* the state's i_d, i_q */
    FJ_CURRENT_PHASE = 1   /* three phase-current ADCs, then Clarke/Park with the measured angle */
} fj_current_source;

/* where theta_e (cos_e, sin_e) comes from */
typedef enum {
    FJ_ANGLE_IDEAL = 0,   /* P gamma theta + theta_e0 exactly */
    FJ_ANGLE_ENCODER = 1  /* P gamma Q(theta) + theta_e0, Q = the motor-side encoder */
} fj_angle_source;

/* where tau_dot and tau_ddot come from */
typedef enum {
    FJ_DERIV_IDEAL = 0,   /* exact, from the plant state and its derivative */
    FJ_DERIV_LEVANT = 1,  /* Levant's robust exact differentiator of the measured torque (= FJC_DIFF_LEVANT) */
    FJ_DERIV_LINEAR = 2   /* cascaded backward differences with first-order low-pass filters (= FJC_DIFF_LINEAR) */
} fj_deriv_source;

/* ------------------------------------------------------------------ sensors */
/* Sensing parameters of one joint (what the user sets). */
typedef struct {
    int kind;            /* fj_sense_kind; FJ_SENSE_IDEAL ignores every other field */
    uint64_t seed;       /* noise seed; the joint index is mixed in, so joints draw independent noise */
    int torque;          /* fj_torque_source */
    double tau_std;      /* torque sensor: Gaussian noise standard deviation [N m], >= 0 */
    double tau_bias;     /* torque sensor: constant bias [N m] */
    double tau_res;      /* torque sensor: quantization step [N m], >= 0 (0: none) */
    int link_bits;       /* link-side encoder (q): 2^bits counts per revolution, 1 .. 40 */
    int motor_bits;      /* motor-side encoder (theta, link side of the gear): 2^bits counts per revolution */
    int current;         /* fj_current_source */
    double i_std;        /* phase current noise standard deviation [A], >= 0 */
    double i_offset[3];  /* phase current offsets [A] */
    double i_gain[3];    /* phase current gain errors [-]: reading (1 + g) i */
    double i_range;      /* ADC range +/- i_range [A], > 0; readings clip to it */
    int i_bits;          /* ADC resolution [bits], 1 .. 32: step 2 i_range / 2^bits */
    int angle;           /* fj_angle_source */
    int delay;           /* 0 or 1: the controller sees the measurement of t_{k-1} (at t_0: that of t_0) */
    int deriv;           /* fj_deriv_source */
    fjc_diff_params diff; /* the differentiator (its kind and T_s are set from deriv and the model's T_s) */
} fj_sensing;

/* Sensing state of one joint (set by fj_sensing_reset). The differentiator's coefficients live here because
 * the sensing hooks keep the model const; they are derived from m->sensing[j] at every reset. */
typedef struct {
    uint64_t rng;          /* splitmix64 counter */
    int have_spare;        /* Box-Muller: a second normal deviate is cached */
    double spare;
    fjc_diff_coeffs dc;
    fjc_diff_state ds;
    int have;              /* a measurement for sample k_last is cached in cur */
    int64_t k_last;
    double cur[8];         /* tau, tau_dot, tau_ddot, i_d, i_q, theta_e, cos_e, sin_e at t_k_last */
    double prev[8];        /* the same at t_{k_last - 1} (delay) */
} fj_sensor_state;

/* Building blocks, also callable from Python to test the statistics of each sensor. */
/* Seed the state's generator (splitmix64 of seed). */
void fj_rng_seed(fj_sensor_state *s, uint64_t seed);
/* Uniform deviate in (0, 1). */
double fj_rng_uniform(fj_sensor_state *s);
/* Standard normal deviate (Box-Muller, polar-free form, pairs cached). */
double fj_rng_normal(fj_sensor_state *s);
/* Encoder reading of an angle [rad] with 2^bits counts per revolution: floor(x / step) step. */
double fj_encoder_read(int bits, double angle);
/* Torque sensor reading [N m] of the true torque tau. */
double fj_torque_sensor_read(const fj_sensing *p, fj_sensor_state *s, double tau);
/* Phase current ADC reading [A] of phase k (0, 1, 2) carrying the true current i. */
double fj_phase_current_read(const fj_sensing *p, fj_sensor_state *s, int k, double i);
/* Measured i_d, i_q from the true i_d, i_q and the cos/sin of the true electrical angle (which set the phase
 * currents) and of the measured angle (which the amplitude-invariant Park transform uses). */
void fj_current_measure(const fj_sensing *p, fj_sensor_state *s, double i_d, double i_q, double cos_e, double sin_e,
                        double cos_m, double sin_m, double *i_d_m, double *i_q_m);

/* The sensing hooks the engine calls. fj_sensing_check validates joint j's parameters (FJ_EARG / FJ_EKIND with
 * err naming "sensing[j].<field>"); fj_sensing_reset sets its state; fj_sense fills the measurement joint j's
 * controller receives at sample k from the plant state x and the true signals `truth` (fj_measure_ideal at t_k,
 * computed once by the engine). FJ_SENSE_IDEAL: meas = truth. A second call at the same k returns the cached
 * reading and draws no new noise. */
/* The bound of |tau'''| the inverter can cause on joint j, b u_max with b = k gamma k_t / (J L) and u_max = (4/3) U0
 * (docs/sensing.md): the Levant differentiator's L for order 2 is a safety factor times this. @pre fj_plant_init(p). */
double fj_levant_bound(const fj_plant *p, int j);
fj_status fj_sensing_check(const fj_sensing *p, int j, double T_s, fj_error *err);
void fj_sensing_reset(const fj_sensing *p, int j, double T_s, fj_sensor_state *s);
void fj_sense(const fj_sensing *p, const fj_plant *pl, int j, fj_sensor_state *s, int64_t k, const double *x,
              const fjc_meas *truth, fjc_meas *meas);

#endif
