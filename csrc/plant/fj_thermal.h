/* The thermal network of one motor (docs/thermal.md): a winding node and, optionally, a housing node between the
 * copper loss and the ambient air, with the winding resistance rising with its temperature and, optionally, the
 * torque constant falling with the magnets'. cffi rules as in fj.h.
 *
 *   C_w dT_w/dt = P - (T_w - T_h) / R_th1
 *   C_h dT_h/dt = (T_w - T_h) / R_th1 - (T_h - T_a) / R_th2,      C_w = tau_w / R_th1,  C_h = tau_m / R_th2
 *   (one node: T_h = T_a, C_w dT_w/dt = P - (T_w - T_a) / R_th1)
 *   P = (3/2) R(T_w) (i_d^2 + i_q^2)    the copper loss in the amplitude-invariant dq frame (docs/model.md §9)
 *   R(T) = R (1 + alpha_R (T - T_ref)),  k_t(T) = k_t (1 + alpha_k (T_m - T_ref)),  T_m = T_h (two nodes), T_w (one)
 *
 * The network is linear in the temperatures, so with P held over a step of h seconds it is advanced exactly by its
 * discrete-time solution, x_{k+1} = x_k + D x_k + G P_k with x the rises over ambient, D = e^{A h} - I and
 * G = A^-1 D b derived once (fj_thermal_init; docs/thermal.md §2). The loss of a step is taken at the winding
 * temperature of its start and the mean current square over it. */
#ifndef FJ_THERMAL_H
#define FJ_THERMAL_H

#include <stdint.h>
#include "fj_base.h"

/* FJ_THERMAL_NONE (a zeroed struct): no thermal state, R and k_t constant (every model before the network). */
typedef enum {
    FJ_THERMAL_NONE = 0,
    FJ_THERMAL_ONE = 1,   /* the winding node alone, against the ambient through R_th1 */
    FJ_THERMAL_TWO = 2    /* winding and housing nodes */
} fj_thermal_kind;

/* What a motor's data sheet gives (docs/thermal.md §1). Temperatures in degrees Celsius. */
typedef struct {
    int kind;          /* fj_thermal_kind */
    double R_th1;      /* thermal resistance winding-housing (one node: winding-ambient) [K/W], > 0 */
    double R_th2;      /* thermal resistance housing-ambient [K/W], > 0 (two nodes) */
    double tau_w;      /* thermal time constant of the winding, C_w R_th1 [s], > 0 */
    double tau_m;      /* thermal time constant of the motor (housing), C_h R_th2 [s], > 0 (two nodes) */
    double T_max;      /* the winding's maximum temperature [C], > T_ambient */
    double T_ambient;  /* ambient temperature T_a [C], > -273.15 */
    double T_ref;      /* temperature of the nominal resistance and torque constant [C] (data sheets: 25) */
    double alpha_R;    /* temperature coefficient of the winding resistance [1/K], 0 .. 0.01 (copper: 0.0039) */
    double alpha_k;    /* temperature coefficient of the torque constant [1/K], -0.01 .. 0 (0: no derating) */
    double T_w0;       /* initial winding temperature [C], > -273.15 */
    double T_h0;       /* initial housing temperature [C] (two nodes), > -273.15 */
} fj_thermal;

/* Derived by fj_thermal_init for a step of h seconds: x_{k+1} = x_k + D x_k + G P (x = (T_w - T_a, T_h - T_a)). */
typedef struct {
    int kind;          /* fj_thermal_kind */
    double h;          /* the step [s] */
    double D[4];       /* e^{A h} - I, row-major [-] */
    double G[2];       /* A^-1 (e^{A h} - I) b, b = (1 / C_w, 0) [K/W] */
    double lambda[2];  /* the eigenvalues of A [1/s] (one node: lambda[0] = -1/tau_w) */
} fj_thermal_coeffs;

/* The network's state and what a run makes of it (fj_thermal_reset, advanced once per step). */
typedef struct {
    double x_w, x_h;   /* the rises of the winding and the housing over the ambient [K]: the network's state */
    double T_w, T_h;   /* winding and housing temperatures T_a + x [C] (one node: T_h = T_a) */
    double T_w_peak;   /* the largest T_w so far [C] */
    int over;          /* T_w has reached T_max */
    double t_over;     /* the time it first did [s] (linear between the steps around it; valid when over) */
    double P;          /* the copper loss of the last step [W] */
    double E;          /* the copper loss energy so far, sum of P h [J] */
    double R;          /* R(T_w) for the next step [ohm] */
    double kappa;      /* k_t(T_m) / k_t for the next step [-] */
} fj_thermal_state;

/* Validates the thermal parameters of joint j (FJ_EARG, FJ_EKIND for an unknown kind, with err naming
 * "joint[j].thermal.<field> (must be ...)");
 * FJ_THERMAL_NONE is always valid. */
fj_status fj_thermal_check(const fj_thermal *p, int j, fj_error *err);
/* The step's coefficients (@pre fj_thermal_check(p) == FJ_OK, h > 0). */
void fj_thermal_init(const fj_thermal *p, double h, fj_thermal_coeffs *c);
/* The state at the initial temperatures, for a winding of nominal resistance R [ohm]. */
void fj_thermal_reset(const fj_thermal *p, double R, fj_thermal_state *s);
/* n steps of the network from s, the time of s being t0 [s]: step k with the mean current square i2[k * stride]
 * [A^2] (i_d^2 + i_q^2 over the step), scaled by 1 / kappa^2 when derate (a current given at the nominal torque
 * constant: the motor needs 1 / kappa times it for the same torque); writes the temperatures at the start of each
 * step into T_w[k * stride], T_h[k * stride] when they are not NULL, and the state at the end into s. R: the
 * nominal resistance [ohm]. The same step as the engine's thermal stage (fj_thermal_impl.h). */
void fj_thermal_run(const fj_thermal *p, const fj_thermal_coeffs *c, double R, int64_t n, const double *i2,
                    int64_t stride, int derate, double t0, fj_thermal_state *s, double *T_w, double *T_h);
/* The periodic steady state of a repeated sequence of n steps (fj_thermal_run's inputs): the temperatures at the
 * start of a period that the period brings back, *T_w0 and *T_h0 [C]. One step is affine in the temperatures, so a
 * period is too; its fixed point is solved directly (with derating, where the current depends on the temperature,
 * repeated until it moves by less than 1e-9 K, at most 100 times). FJ_EARG (err: "thermal (no periodic steady
 * state: ...)") when there is none: the loss grows with the temperature faster than the network sheds it (thermal
 * runaway), or the iteration does not settle. */
fj_status fj_thermal_periodic(const fj_thermal *p, const fj_thermal_coeffs *c, double R, int64_t n, const double *i2,
                              int64_t stride, int derate, double *T_w0, double *T_h0, fj_error *err);

#endif
