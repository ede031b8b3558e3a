/* Sensing layer between the plant and the controllers (see fj_sense.h and docs/sensing.md).
 *
 * At every sample t_k the engine calls fj_sense once per joint (and once more at reset for t_0; the reading of
 * a sample is cached, so a second call at the same k returns the same measurement and draws no new noise).
 * FJ_SENSE_IDEAL is exactly fj_measure_ideal. FJ_SENSE_MODEL chains, per joint:
 *   1. angle:    theta_m = Q_motor(theta),  theta_e,m = P gamma theta_m + theta_e0         (or exact)
 *   2. torque:   sensor   tau_m = Q_res(tau + b + std n)
 *                encoders tau_m = k (Q_motor(theta) - Q_link(q)),  Q(x) = floor(x / s) s, s = 2 pi / 2^bits
 *   3. currents: i_k = i_d cos theta_k - i_q sin theta_k (true angle), read by the ADCs, then
 *                i_d,m = (2/3) sum_k i_k,m cos theta_k,m,  i_q,m = -(2/3) sum_k i_k,m sin theta_k,m (measured angle)
 *   4. tau_dot, tau_ddot: exact, or a differentiator (fjc_diff.c) of order >= 1 fed with tau_m
 *   5. delay:    the controller receives the measurement of t_{k-1} (at t_0: that of t_0).
 * No allocation, no globals: the noise generator is a splitmix64 counter in the joint's state. */
#include "fj_sense.h"
#include "fj_plant_impl.h"
#include <stdio.h>
#include <string.h>

#define TWO_PI 6.28318530717958647692

/* ------------------------------------------------------------------ random numbers */
/* splitmix64 (Steele, Lea, Flood 2014): x += golden gamma; output = mix(x). */
static uint64_t splitmix64(uint64_t *x) {
    uint64_t z = (*x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

void fj_rng_seed(fj_sensor_state *s, uint64_t seed) {
    uint64_t x = seed;
    s->rng = splitmix64(&x);
    s->have_spare = 0;
    s->spare = 0.0;
}

/* u = (top 53 bits + 0.5) / 2^53, in (0, 1) */
double fj_rng_uniform(fj_sensor_state *s) {
    return ((double)(splitmix64(&s->rng) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/* Box-Muller: n1 = r cos(2 pi u2), n2 = r sin(2 pi u2), r = sqrt(-2 ln u1); n2 is cached for the next call. */
double fj_rng_normal(fj_sensor_state *s) {
    if (s->have_spare) {
        s->have_spare = 0;
        return s->spare;
    }
    const double u1 = fj_rng_uniform(s), u2 = fj_rng_uniform(s);
    const double r = sqrt(-2.0 * log(u1));
    double sn, cs;
    fj_sincos(TWO_PI * u2, &sn, &cs);
    s->spare = r * sn;
    s->have_spare = 1;
    return r * cs;
}

/* ------------------------------------------------------------------ sensors */
/* Q(x) = floor(x / s) s, s = 2 pi / 2^bits: the encoder reports the index of the count it is in. */
double fj_encoder_read(int bits, double angle) {
    const double step = TWO_PI / ldexp(1.0, bits);
    return floor(angle / step) * step;
}

/* tau_m = Q_res(tau + bias + std n), Q_res(x) = res round(x / res) (res = 0: no quantization) */
double fj_torque_sensor_read(const fj_sensing *p, fj_sensor_state *s, double tau) {
    double v = tau + p->tau_bias;
    if (p->tau_std > 0.0) v += p->tau_std * fj_rng_normal(s);
    if (p->tau_res > 0.0) v = p->tau_res * nearbyint(v / p->tau_res);
    return v;
}

/* ADC of phase k: x = (1 + g_k) i + o_k + std n, clipped to [-R, R); code = floor((x + R) / D), D = 2R / 2^bits,
 * clipped to [0, 2^bits - 1]; reading = -R + (code + 1/2) D (the centre of the bin). */
double fj_phase_current_read(const fj_sensing *p, fj_sensor_state *s, int k, double i) {
    double x = (1.0 + p->i_gain[k]) * i + p->i_offset[k];
    if (p->i_std > 0.0) x += p->i_std * fj_rng_normal(s);
    const double R = p->i_range;
    const double nbins = ldexp(1.0, p->i_bits);
    const double D = 2.0 * R / nbins;
    double code = floor((x + R) / D);
    if (code < 0.0) code = 0.0;
    if (code > nbins - 1.0) code = nbins - 1.0;
    return -R + (code + 0.5) * D;
}

void fj_current_measure(const fj_sensing *p, fj_sensor_state *s, double i_d, double i_q, double cos_e, double sin_e,
                        double cos_m, double sin_m, double *i_d_m, double *i_q_m) {
    /* true phase currents i_k = i_d cos theta_k - i_q sin theta_k (true angle), read by the ADCs */
    double ia, ib, i[3];
    fjc_inv_park(cos_e, sin_e, i_d, i_q, &ia, &ib);
    fjc_inv_clarke(ia, ib, i);
    const double m1 = fj_phase_current_read(p, s, 0, i[0]);
    const double m2 = fj_phase_current_read(p, s, 1, i[1]);
    const double m3 = fj_phase_current_read(p, s, 2, i[2]);
    /* amplitude-invariant Park with the measured angle */
    fjc_park(cos_m, sin_m, m1, m2, m3, i_d_m, i_q_m);
}

double fj_levant_bound(const fj_plant *p, int j) {
    const fj_joint *jp = &p->joint[j];
    return jp->k * jp->gamma * p->k_t[j] / (jp->J * jp->L) * p->u_max[j];
}

/* ------------------------------------------------------------------ hooks */
static fj_status bad(fj_error *err, int j, const char *field, double value) {
    snprintf(err->field, sizeof err->field, "sensing[%d].%s", j, field);
    err->value = value;
    return FJ_EARG;
}

/* 1 if lo <= |v| <= hi (zero_ok: or v == 0): the sane ranges of docs/sensing.md, beyond which a quantization step
 * or a differentiator gain under- or overflows in double arithmetic and the readings are meaningless */
static int within(double v, double lo, double hi, int zero_ok) {
    return (zero_ok && v == 0.0) || (fabs(v) >= lo && fabs(v) <= hi);
}

fj_status fj_sensing_check(const fj_sensing *p, int j, double T_s, fj_error *err) {
    if (p->kind == FJ_SENSE_IDEAL) return FJ_OK;
    if (p->kind != FJ_SENSE_MODEL) {
        snprintf(err->field, sizeof err->field, "sensing[%d].kind", j);
        err->value = p->kind;
        return FJ_EKIND;
    }
    if (p->torque < FJ_TORQUE_IDEAL || p->torque > FJ_TORQUE_ENCODERS) return bad(err, j, "torque", p->torque);
    if (p->current < FJ_CURRENT_IDEAL || p->current > FJ_CURRENT_PHASE) return bad(err, j, "current", p->current);
    if (p->angle < FJ_ANGLE_IDEAL || p->angle > FJ_ANGLE_ENCODER) return bad(err, j, "angle", p->angle);
    if (p->deriv < FJ_DERIV_IDEAL || p->deriv > FJ_DERIV_LINEAR) return bad(err, j, "deriv", p->deriv);
    if (p->delay != 0 && p->delay != 1) return bad(err, j, "delay", p->delay);
    if (p->torque == FJ_TORQUE_SENSOR) {
        if (!(p->tau_std >= 0.0) || !isfinite(p->tau_std)) return bad(err, j, "tau_std", p->tau_std);
        if (!isfinite(p->tau_bias)) return bad(err, j, "tau_bias", p->tau_bias);
        if (!(p->tau_res >= 0.0) || !isfinite(p->tau_res)) return bad(err, j, "tau_res", p->tau_res);
        if (!within(p->tau_std, 0.0, 1e6, 1)) return bad(err, j, "tau_std (must be 0 .. 1e6 N m)", p->tau_std);
        if (!within(p->tau_bias, 0.0, 1e6, 1)) return bad(err, j, "tau_bias (must be -1e6 .. 1e6 N m)", p->tau_bias);
        if (!within(p->tau_res, 1e-12, 1e6, 1))
            return bad(err, j, "tau_res (must be 0 or 1e-12 .. 1e6 N m)", p->tau_res);
    }
    if (p->torque == FJ_TORQUE_ENCODERS && (p->link_bits < 1 || p->link_bits > 40))
        return bad(err, j, "link_bits", p->link_bits);
    if ((p->torque == FJ_TORQUE_ENCODERS || p->angle == FJ_ANGLE_ENCODER) && (p->motor_bits < 1 || p->motor_bits > 40))
        return bad(err, j, "motor_bits", p->motor_bits);
    if (p->current == FJ_CURRENT_PHASE) {
        if (!(p->i_std >= 0.0) || !isfinite(p->i_std)) return bad(err, j, "i_std", p->i_std);
        if (!(p->i_range > 0.0) || !isfinite(p->i_range)) return bad(err, j, "i_range", p->i_range);
        if (p->i_bits < 1 || p->i_bits > 32) return bad(err, j, "i_bits", p->i_bits);
        if (!within(p->i_range, 1e-6, 1e6, 0)) return bad(err, j, "i_range (must be 1e-6 .. 1e6 A)", p->i_range);
        if (!within(p->i_std, 0.0, 1e6, 1)) return bad(err, j, "i_std (must be 0 .. 1e6 A)", p->i_std);
        for (int k = 0; k < 3; ++k) {
            if (!isfinite(p->i_offset[k])) return bad(err, j, "i_offset", p->i_offset[k]);
            if (!(p->i_gain[k] > -1.0) || !isfinite(p->i_gain[k])) return bad(err, j, "i_gain", p->i_gain[k]);
            if (!within(p->i_offset[k], 0.0, 1e6, 1))
                return bad(err, j, "i_offset (must be -1e6 .. 1e6 A)", p->i_offset[k]);
            if (!(p->i_gain[k] <= 1e3)) return bad(err, j, "i_gain (must be > -1 and <= 1000)", p->i_gain[k]);
        }
    }
    if (p->deriv != FJ_DERIV_IDEAL) {
        fjc_diff_params dp = p->diff;
        fjc_diff_coeffs dc;
        dp.kind = p->deriv;
        dp.T_s = T_s;
        if (dp.order < 1 || dp.order > FJC_DIFF_MAX_ORDER) return bad(err, j, "diff.order", dp.order);
        if (p->deriv == FJ_DERIV_LEVANT && (!(dp.L > 0.0) || !isfinite(dp.L))) return bad(err, j, "diff.L", dp.L);
        if (p->deriv == FJ_DERIV_LEVANT && !within(dp.L, 1e-6, 1e30, 0))
            return bad(err, j, "diff.L (must be 1e-6 .. 1e30)", dp.L);
        if (p->deriv == FJ_DERIV_LEVANT && (dp.scheme < 0 || dp.scheme > 2))
            return bad(err, j, "diff.scheme", dp.scheme);
        if (p->deriv == FJ_DERIV_LINEAR && (!(dp.T_f >= 0.0) || !isfinite(dp.T_f)))
            return bad(err, j, "diff.T_f", dp.T_f);
        if (fjc_diff_init(&dp, &dc) != FJC_OK) return bad(err, j, "diff", 0.0);
    }
    return FJ_OK;
}

void fj_sensing_reset(const fj_sensing *p, int j, double T_s, fj_sensor_state *s) {
    memset(s, 0, sizeof *s);
    /* joint j draws from stream seed + (j + 1) golden gammas, so joints are independent for any seed */
    fj_rng_seed(s, p->seed + 0x9E3779B97F4A7C15ULL * (uint64_t)(j + 1));
    if (p->kind == FJ_SENSE_MODEL && p->deriv != FJ_DERIV_IDEAL) {
        fjc_diff_params dp = p->diff;
        dp.kind = p->deriv;
        dp.T_s = T_s;
        fjc_diff_init(&dp, &s->dc); /* validated by fj_sensing_check */
        fjc_diff_reset(&s->ds);
    }
}

static void put(fjc_meas *meas, const double *v) {
    meas->tau = v[0];
    meas->tau_dot = v[1];
    meas->tau_ddot = v[2];
    meas->i_d = v[3];
    meas->i_q = v[4];
    meas->theta_e = v[5];
    meas->cos_e = v[6];
    meas->sin_e = v[7];
}

void fj_sense(const fj_sensing *p, const fj_plant *pl, int j, fj_sensor_state *s, int64_t k, const double *x,
              const fjc_meas *truth, fjc_meas *meas) {
    if (p->kind == FJ_SENSE_IDEAL) {
        *meas = *truth;
        return;
    }
    if (s->have && s->k_last == k) { /* this sample was read already (reset, then the first step) */
        put(meas, p->delay ? s->prev : s->cur);
        return;
    }
    const int n = pl->n;
    const fj_joint *jp = &pl->joint[j];
    const fjc_meas ideal = *truth;
    double v[8];
    /* 1. angle */
    const double th = x[2 * n + j];
    const double th_m = (p->torque == FJ_TORQUE_ENCODERS || p->angle == FJ_ANGLE_ENCODER)
                            ? fj_encoder_read(p->motor_bits, th) : th;
    if (p->angle == FJ_ANGLE_ENCODER) {
        v[5] = jp->P * jp->gamma * th_m + jp->theta_e0;
        fj_sincos(v[5], &v[7], &v[6]);
    } else {
        v[5] = ideal.theta_e;
        v[6] = ideal.cos_e;
        v[7] = ideal.sin_e;
    }
    /* 2. torque */
    switch (p->torque) {
    case FJ_TORQUE_SENSOR: v[0] = fj_torque_sensor_read(p, s, ideal.tau); break;
    case FJ_TORQUE_ENCODERS: v[0] = jp->k * (th_m - fj_encoder_read(p->link_bits, x[j])); break;
    default: v[0] = ideal.tau; break;
    }
    /* 3. currents */
    if (p->current == FJ_CURRENT_PHASE) {
        fj_current_measure(p, s, ideal.i_d, ideal.i_q, ideal.cos_e, ideal.sin_e, v[6], v[7], &v[3], &v[4]);
    } else {
        v[3] = ideal.i_d;
        v[4] = ideal.i_q;
    }
    /* 4. torque derivatives */
    if (p->deriv == FJ_DERIV_IDEAL) {
        v[1] = ideal.tau_dot;
        v[2] = ideal.tau_ddot;
    } else {
        double y[FJC_DIFF_NS];
        fjc_diff_step(&s->dc, &s->ds, v[0], y);
        v[1] = y[1];
        v[2] = s->dc.order >= 2 ? y[2] : 0.0; /* order 1 estimates tau_dot only: tau_ddot = 0 */
    }
    /* 5. delay */
    if (!s->have) memcpy(s->prev, v, sizeof v);
    else memcpy(s->prev, s->cur, sizeof v);
    memcpy(s->cur, v, sizeof v);
    s->have = 1;
    s->k_last = k;
    put(meas, p->delay ? s->prev : s->cur);
}
