/* flexjoint plant (csrc/plant/): elastic joints with motor-side mechanics, PMSM dq electrics and the inverters, on
 * top of an arm of csrc/dyn/ (docs/model.md §2-5). cffi rules as in fj.h.
 *
 * State layout of an n-joint plant, x[]:  x[i] = q_i, x[n+i] = q_dot_i, x[2n+i] = theta_i, x[3n+i] = theta_dot_i,
 * x[4n+i] = i_d,i, x[5n+i] = i_q,i  (the 6 n physical states), then x[6n+i] = E_in,i (electrical energy delivered,
 * (3/2)(u_d i_d + u_q i_q)) and x[7n+i] = E_loss,i (energy dissipated: copper, motor-side viscous, link friction,
 * joint damping). */
#ifndef FJ_PLANT_H
#define FJ_PLANT_H

#include "fj_base.h"
#include "fj_dyn.h"
#include "fj_inverter.h"
#include "fj_thermal.h"
#include "fjc.h"

#define FJ_NX_PER_JOINT 6
#define FJ_NE_PER_JOINT 2
#define FJ_MAX_STATE 96

/* One elastic joint with its motor (docs/model.md §3-4); its inverter is fj_plant.inverter[j], its motor's thermal
 * network fj_plant.thermal[j]. */
typedef struct {
    double k;        /* joint stiffness [N m/rad] */
    double d;        /* joint damping [N m s/rad]: tau = k (theta - q) + d (theta_dot - q_dot); 0 = the paper's joint */
    double J;        /* motor+gear inertia reflected to the link side [kg m^2] */
    double gamma;    /* gear ratio [-] */
    double k_omega;  /* motor-side viscous disturbance coefficient tau_ds = k_omega theta_dot [N m s/rad] */
    double R;        /* stator resistance [ohm] */
    double L;        /* stator inductance L_d = L_q [H] */
    double lambda0;  /* permanent-magnet flux linkage [Wb] */
    double P;        /* pole pairs [-] */
    double theta_e0; /* electrical angle offset [rad] */
} fj_joint;

/* The plant's constants in the form the derivative uses them, derived once by fj_plant_init (docs/model.md §2-4):
 * no divisions by constant parameters on the hot path. */
typedef struct {
    fj_planar2_consts arm2;        /* FJ_ARM_PLANAR2 only */
    double k_v[FJ_MAX_JOINTS];     /* viscous link friction [N m s/rad] */
    double k_c[FJ_MAX_JOINTS];     /* Coulomb link friction [N m] */
    double inv_eps_c;              /* 1 / eps_c [s/rad] */
    double k[FJ_MAX_JOINTS];       /* stiffness [N m/rad] */
    double d[FJ_MAX_JOINTS];       /* joint damping [N m s/rad] */
    int damped;                    /* some d[i] != 0: the planar fast path (no damping term) does not apply */
    int cs;                        /* the n-joint path passes sin/cos of q to the arm (the serial ABA) */
    double inv_J[FJ_MAX_JOINTS];   /* 1/J [1/(kg m^2)] */
    double gkt[FJ_MAX_JOINTS];     /* gamma k_t [N m/A] (link side) */
    double k_om[FJ_MAX_JOINTS];    /* k_omega [N m s/rad] */
    double R15[FJ_MAX_JOINTS];     /* (3/2) R [ohm] */
    double inv_L[FJ_MAX_JOINTS];   /* 1/L [1/H] */
    double Pg[FJ_MAX_JOINTS];      /* P gamma: omega_e = P gamma theta_dot [-] */
    double RL[FJ_MAX_JOINTS];      /* R / L [1/s] */
    double lamL[FJ_MAX_JOINTS];    /* lambda0 / L [Wb/H = A] */
    int ideal_any;                 /* some joint is an ideal torque source (fj_plant_set_ideal) */
    int ideal[FJ_MAX_JOINTS];      /* joint i is one: the motor side follows the link, tau = tau_d (docs/task.md §5) */
    int thermal_any;               /* some joint has a thermal network: R15, RL, gkt, lamL follow its temperatures
                                    * (the engine's thermal stage, docs/thermal.md §3) */
} fj_plant_coeffs;

/* The robot: an arm and one joint + motor + inverter per link. */
typedef struct {
    int n;                             /* joints (= arm.n) */
    fj_arm arm;
    fj_joint joint[FJ_MAX_JOINTS];
    fj_inverter inverter[FJ_MAX_JOINTS];
    fj_thermal thermal[FJ_MAX_JOINTS]; /* each motor's thermal network (fj_thermal.h); FJ_THERMAL_NONE when zeroed:
                                        * R and k_t constant (a separate array: the joints' stride stays that of
                                        * the sample loop's hot accesses) */
    /* derived by fj_plant_init, do not set */
    double k_t[FJ_MAX_JOINTS];         /* torque constant (3/2) P lambda0 [N m/A] */
    double u_max[FJ_MAX_JOINTS];       /* largest dq voltage an active switching vector gives, (4/3) U0 [V] */
    fj_plant_coeffs c;                 /* the derivative's constants */
} fj_plant;

/* Validates the arm, the joints (their thermal networks too) and each inverter's U0 (FJ_EARG / FJ_EKIND with err naming the field) and derives
 * k_t, u_max and the coefficients c. The inverters' other fields are checked against their drives by the engine. */
fj_status fj_plant_init(fj_plant *p, fj_error *err);
/* Make joint j an ideal joint-torque source (the rigid-limit reference of docs/task.md §5, not a drive one can
 * build): its motor and electrics take no part (their coefficients zeroed), its motor side moves with the link
 * (theta_dot = q_dot, theta_ddot = q_ddot), and the caller sets theta = q + tau_d / k at every sample
 * (fj_plant_ideal_hold), so that the joint torque is tau_d throughout the sample. @pre fj_plant_init(p). */
void fj_plant_set_ideal(fj_plant *p, int j);
/* Full derivative dx = f(x, u_dq) of the 8 n states, with dq voltages held. @pre fj_plant_init(p). */
void fj_deriv(const fj_plant *p, const double *x, const double *u_d, const double *u_q, double *dx);
/* Energies of the conservative part: kinetic (links + motors), spring, gravity, magnetic [J]. @pre fj_plant_init. */
void fj_energy(const fj_plant *p, const double *x, double *kinetic, double *spring, double *gravity,
               double *magnetic);
/* Park transform of phase voltages (docs/model.md §5) at electrical angle theta_e. */
void fj_park(double theta_e, double u1, double u2, double u3, double *u_d, double *u_q);
/* Averaged inverter: clip (u_d, u_q) to the voltage hexagon of circumradius (4/3) U0. Returns 1 if clipped. */
int fj_avg_inverter(double theta_e, double U0, double *u_d, double *u_q);
/* True signals of joint j from the state x and its derivative xdot (docs/model.md §8). */
void fj_measure_ideal(const fj_plant *p, const double *x, const double *xdot, int j, fjc_meas *meas);

#endif
