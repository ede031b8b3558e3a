/* One step of a motor's thermal network (fj_thermal.h), inline for the engine's thermal stage and for the
 * building blocks of fj_thermal.c, so that the plant and the static check advance it with the same code. Internal. */
#ifndef FJ_THERMAL_IMPL_H
#define FJ_THERMAL_IMPL_H
#include "fj_thermal.h"

/* R(T_w) = R (1 + alpha_R (T_w - T_ref))  [ohm] */
static inline double fj_thermal_R(const fj_thermal *p, double R, double T_w) {
    return R * (1.0 + p->alpha_R * (T_w - p->T_ref));
}

/* kappa = k_t(T_m) / k_t = 1 + alpha_k (T_m - T_ref), T_m the housing (two nodes) or the winding (one node)  [-] */
static inline double fj_thermal_kappa(const fj_thermal *p, double T_w, double T_h) {
    return 1.0 + p->alpha_k * ((p->kind == FJ_THERMAL_TWO ? T_h : T_w) - p->T_ref);
}

/* One step from t [s], with the step's mean current square i2 [A^2]:
 *   P = (3/2) R(T_w(t)) i2,   x(t + h) = x(t) + D x(t) + G P   (x = (T_w - T_a, T_h - T_a), held P: exact)
 * (the rises are the state, the temperatures are derived from them: a step's rise is not lost against T_a),
 * then the peak, the first time T_w reaches T_max (linear between t and t + h), the loss energy, and R(T_w) and
 * kappa for the next step. R: the nominal resistance [ohm]. */
static inline void fj_thermal_step(const fj_thermal *p, const fj_thermal_coeffs *c, double R, fj_thermal_state *s,
                                   double i2, double t) {
    const double P = 1.5 * s->R * i2;
    const double xw = s->x_w, xh = s->x_h;
    double nw, nh = 0.0;
    if (c->kind == FJ_THERMAL_TWO) {
        nw = xw + ((c->D[0] * xw + c->D[1] * xh) + c->G[0] * P);
        nh = xh + ((c->D[2] * xw + c->D[3] * xh) + c->G[1] * P);
    } else {
        nw = xw + (c->D[0] * xw + c->G[0] * P);
    }
    const double T_old = s->T_w;
    s->x_w = nw;
    s->x_h = nh;
    s->T_w = p->T_ambient + nw;
    s->T_h = p->T_ambient + nh;
    if (s->T_w > s->T_w_peak) s->T_w_peak = s->T_w;
    if (!s->over && s->T_w >= p->T_max) {
        s->over = 1;
        s->t_over = t + c->h * (p->T_max - T_old) / (s->T_w - T_old);
    }
    s->P = P;
    s->E += P * c->h;
    s->R = fj_thermal_R(p, R, s->T_w);
    s->kappa = fj_thermal_kappa(p, s->T_w, s->T_h);
}
#endif
