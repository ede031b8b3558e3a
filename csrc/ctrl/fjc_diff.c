/* Differentiators of a sampled signal f_k = f(k tau), tau = T_s (docs/sensing.md §3-4), in the controller
 * library's precision fjc_real.
 *
 * Levant's arbitrary-order robust exact differentiator, recursive form (Levant 2003), order n:
 *
 *     z_0' = v_0,      v_0 = -mu_0 |z_0 - f|^(n/(n+1)) sign(z_0 - f) + z_1
 *     z_i' = v_i,      v_i = -mu_i |z_i - v_{i-1}|^((n-i)/(n-i+1)) sign(z_i - v_{i-1}) + z_{i+1},  0 < i < n
 *     z_n' = -lambda_0 L sign(z_n - v_{n-1})
 *     mu_i = lambda_{n-i} L^(1/(n-i+1)),   (lambda_0 .. lambda_5) = (1.1, 1.5, 2, 3, 5, 8)
 *
 * L bounds |f^(n+1)|. Stage i's exponent is (n-i)/(n-i+1), its gain lambda_{n-i}: stage 0 takes the largest
 * gain of the first n+1 of the list, the last stage lambda_0 = 1.1 (n = 2: 2, 1.5, 1.1).
 *
 * Equivalent non-recursive form. With sigma_0 = z_0 - f and sigma_i = z_i - v_{i-1}, the recursion gives
 * sigma_{i+1} = mu_i |sigma_i|^alpha_i sign(sigma_i) identically, so every correction is a function of sigma_0:
 *
 *     z_i' = z_{i+1} - kappa_i |sigma_0|^((n-i)/(n+1)) sign(sigma_0),   z_n' in -lambda_0 L Sign(sigma_0)
 *     kappa_0 = mu_0,   kappa_i = mu_i kappa_{i-1}^((n-i)/(n-i+1))
 *
 * Discretization (default FJ_LEVANT_IMPLICIT): implicit Euler of that system, z^+ = z + tau (A z^+ - c(sigma^+)),
 * A the shift (z_i' = z_{i+1}), with Sign set-valued at 0. Then z^+ = N (z - tau c), N = (I - tau A)^-1, and
 * sigma = z_0^+ - f_{k+1} solves the scalar monotone inclusion
 *
 *     sigma + sum_{j<n} tau^(j+1) kappa_j |sigma|^((n-j)/(n+1)) sign(sigma) + tau^(n+1) lambda_0 L Sign(sigma)
 *         ∋ p,      p = (N z)_0 - f_{k+1}.
 *
 * If |p| <= tau^(n+1) lambda_0 L, sigma = 0 and Sign = p / (tau^(n+1) lambda_0 L); otherwise, with
 * w = |sigma|^(1/(n+1)), h(w) = w^(n+1) + sum_j tau^(j+1) kappa_j w^(n-j) = |p| - tau^(n+1) lambda_0 L, a
 * convex increasing polynomial, solved by Newton (monotone from the right, warm-started).
 * On sigma = 0 the states are backward differences, z_j = nabla^j f / tau^j, so the outputs are mapped by the
 * Newton backward-difference formula (tau d/dt = -ln(1 - nabla)), truncated at degree n:
 *
 *     y_m = sum_{j=m..n} a_{m,j} tau^(j-m) z_j,    a_{m,j} = [x^j] (-ln(1 - x))^m,
 *
 * which is exact for polynomials of degree <= n (cf. Seeber 2024, outputs as linear combinations of states).
 *
 * FJ_LEVANT_EULER: explicit Euler of the recursive form; FJ_LEVANT_TAYLOR: the same plus the Taylor terms
 * sum_{s=2}^{n-i} tau^s/s! z_{i+s} (Livne & Levant 2014). Both output z(t_k), which has seen f up to t_{k-1}.
 *
 * Linear baseline (FJ_DERIV_LINEAR): g_0 = f, and for i = 1..n
 *     g_i <- g_i + a (nabla g_{i-1} / tau - g_i),   a = tau / (T_f + tau)
 * (a backward difference followed by a first-order low-pass T_f g' = u - g, backward Euler). */
#include "fjc_diff.h"
#include "fjc_math_impl.h"

/* Newton stops when a step changes w by less than this, relatively (about 2 ulp) */
#ifdef FJC_SINGLE_PRECISION
#define NEWTON_RTOL (FJC_R(2.0) * FJC_EPS)
#else
#define NEWTON_RTOL 4e-16
#endif

static const fjc_real LEVANT_LAMBDA[FJC_DIFF_NS] = {FJC_R(1.1), FJC_R(1.5), FJC_R(2.0),
                                                    FJC_R(3.0), FJC_R(5.0), FJC_R(8.0)};

static fjc_real sgn(fjc_real x) { return (x > FJC_R(0.0)) - (x < FJC_R(0.0)); }

fjc_status fjc_diff_init(const fjc_diff_params *p, fjc_diff_coeffs *c) {
    if (p->kind != FJC_DIFF_LEVANT && p->kind != FJC_DIFF_LINEAR) return FJC_EARG; 
    if (p->order < 1 || p->order > FJC_DIFF_MAX_ORDER) return FJC_EARG;
    if (!(p->T_s > FJC_R(0.0)) || !isfinite(p->T_s)) return FJC_EARG;
    const int n = p->order;
    const fjc_real tau = p->T_s;
    for (int i = 0; i < FJC_DIFF_NS; ++i) {
        c->mu[i] = c->alpha[i] = c->kappa[i] = c->taylor[i] = FJC_R(0.0);
        for (int j = 0; j < FJC_DIFF_NS; ++j) c->out[i][j] = FJC_R(0.0);
    }
    for (int i = 0; i < FJC_DIFF_NP; ++i) c->poly[i] = FJC_R(0.0);
    c->kind = p->kind;
    c->order = n;
    c->scheme = p->scheme;
    c->tau = tau;
    c->lam0L = c->thresh = c->a_lp = FJC_R(0.0);
    if (p->kind == FJC_DIFF_LINEAR) {
        if (!(p->T_f >= FJC_R(0.0)) || !isfinite(p->T_f)) return FJC_EARG;
        c->a_lp = tau / (p->T_f + tau);
        return FJC_OK;
    }
    if (p->scheme < FJC_LEVANT_IMPLICIT || p->scheme > FJC_LEVANT_TAYLOR) return FJC_EARG;
    if (!(p->L > FJC_R(0.0)) || !isfinite(p->L)) return FJC_EARG;
    const fjc_real L = p->L;
    /* recursive gains and exponents: stage i uses lambda_{n-i} L^(1/(n-i+1)), exponent (n-i)/(n-i+1) */
    for (int i = 0; i < n; ++i) {
        c->mu[i] = LEVANT_LAMBDA[n - i] * FJC_POW(L, FJC_R(1.0) / (n - i + 1));
        c->alpha[i] = (fjc_real)(n - i) / (fjc_real)(n - i + 1);
    }
    c->lam0L = LEVANT_LAMBDA[0] * L;
    /* equivalent non-recursive gains: kappa_0 = mu_0, kappa_i = mu_i kappa_{i-1}^alpha_i */
    c->kappa[0] = c->mu[0];
    for (int i = 1; i < n; ++i) c->kappa[i] = c->mu[i] * FJC_POW(c->kappa[i - 1], c->alpha[i]);
    /* h(w) = w^(n+1) + sum_{j<n} tau^(j+1) kappa_j w^(n-j): poly[d] is the coefficient of w^d */
    c->poly[n + 1] = FJC_R(1.0);
    fjc_real tp = tau;
    for (int j = 0; j < n; ++j) {
        c->poly[n - j] = tp * c->kappa[j];
        tp *= tau;
    }
    c->thresh = tp * c->lam0L; /* tau^(n+1) lambda_0 L */
    /* Taylor terms tau^s / s! */
    c->taylor[0] = FJC_R(1.0);
    for (int s = 1; s <= n; ++s) c->taylor[s] = c->taylor[s - 1] * tau / s;
    /* output map: a_{m,j} = [x^j] (-ln(1-x))^m truncated at degree n, times tau^(j-m) */
    fjc_real base[FJC_DIFF_NS] = {FJC_R(0.0)}, powm[FJC_DIFF_NS] = {FJC_R(0.0)}, tmp[FJC_DIFF_NS];
    for (int j = 1; j <= n; ++j) base[j] = FJC_R(1.0) / j;
    powm[0] = FJC_R(1.0);
    for (int m = 0; m <= n; ++m) {
        for (int j = m; j <= n; ++j) c->out[m][j] = powm[j] * FJC_POW(tau, j - m);
        /* powm <- powm * base, truncated */
        for (int j = 0; j <= n; ++j) {
            fjc_real acc = FJC_R(0.0);
            for (int i = 0; i <= j; ++i) acc += powm[i] * base[j - i];
            tmp[j] = acc;
        }
        for (int j = 0; j <= n; ++j) powm[j] = tmp[j];
    }
    return FJC_OK;
}

void fjc_diff_reset(fjc_diff_state *s) {
    for (int i = 0; i < FJC_DIFF_NS; ++i) s->z[i] = s->prev[i] = FJC_R(0.0);
    s->w = FJC_R(0.0);
    s->started = 0;
    s->n_newton = 0;
}

/* Newton solve of h(w) = r > 0 (h convex increasing, h(0) = 0); returns w > 0. */
static fjc_real solve_h(const fjc_diff_coeffs *c, fjc_diff_state *s, fjc_real r) {
    const int deg = c->order + 1;
    fjc_real w = s->w;
    if (!(w > FJC_R(0.0)) || !isfinite(w)) {
        /* upper bound of the root: h(w) >= poly[d] w^d for every d, so the root is <= (r/poly[d])^(1/d) */
        w = FJC_INF;
        for (int d = 1; d <= deg; ++d)
            if (c->poly[d] > FJC_R(0.0)) {
                const fjc_real b = FJC_POW(r / c->poly[d], FJC_R(1.0) / d);
                if (b < w) w = b;
            }
    }
    for (int it = 0; it < 60; ++it) {
        fjc_real h = c->poly[deg], dh = FJC_R(0.0);
        for (int d = deg - 1; d >= 0; --d) { /* Horner for h and h' */
            dh = dh * w + h;
            h = h * w + c->poly[d];
        }
        const fjc_real step = (h - r) / dh;
        fjc_real wn = w - step;
        if (!(wn > FJC_R(0.0))) wn = FJC_R(0.5) * w; /* cannot happen from the right; a guard for rounding */
        s->n_newton += 1;
        if (FJC_FABS(wn - w) <= NEWTON_RTOL * w) {
            w = wn;
            break;
        }
        w = wn;
    }
    s->w = w;
    return w;
}

static void levant_implicit(const fjc_diff_coeffs *c, fjc_diff_state *s, fjc_real f, fjc_real *y) {
    const int n = c->order;
    const fjc_real tau = c->tau;
    fjc_real *z = s->z;
    /* p = (N z)_0 - f, (N z)_i = z_i + tau (N z)_{i+1} */
    fjc_real q = z[n];
    for (int i = n - 1; i >= 0; --i) q = z[i] + tau * q;
    const fjc_real p = q - f;
    fjc_real corr[FJC_DIFF_NS];
    if (FJC_FABS(p) <= c->thresh) {
        /* sigma = 0: only the last stage acts, Sign = p / thresh in [-1, 1] */
        for (int j = 0; j < n; ++j) corr[j] = FJC_R(0.0);
        corr[n] = c->lam0L * (p / c->thresh);
    } else {
        const fjc_real sg = sgn(p);
        const fjc_real w = solve_h(c, s, FJC_FABS(p) - c->thresh);
        /* c_j = kappa_j w^(n-j) sign, j < n; c_n = lambda_0 L sign */
        fjc_real wp = w;
        for (int j = n - 1; j >= 0; --j) {
            corr[j] = c->kappa[j] * wp * sg;
            wp *= w;
        }
        corr[n] = c->lam0L * sg;
    }
    /* z^+ = N (z - tau c): backward recursion z_n^+ = y_n, z_i^+ = y_i + tau z_{i+1}^+ */
    fjc_real zn = z[n] - tau * corr[n];
    z[n] = zn;
    for (int i = n - 1; i >= 0; --i) {
        z[i] = (z[i] - tau * corr[i]) + tau * z[i + 1];
    }
    /* outputs y_m = sum_j out[m][j] z_j */
    for (int m = 0; m <= n; ++m) {
        fjc_real acc = FJC_R(0.0);
        for (int j = n; j >= m; --j) acc += c->out[m][j] * z[j];
        y[m] = acc;
    }
}

static void levant_explicit(const fjc_diff_coeffs *c, fjc_diff_state *s, fjc_real f, fjc_real *y) {
    const int n = c->order;
    const fjc_real tau = c->tau;
    fjc_real *z = s->z;
    fjc_real v[FJC_DIFF_NS];
    for (int i = 0; i <= n; ++i) y[i] = z[i];
    /* recursive form: sigma_0 = z_0 - f, sigma_i = z_i - v_{i-1} */
    fjc_real target = f;
    for (int i = 0; i < n; ++i) {
        const fjc_real e = z[i] - target;
        v[i] = -c->mu[i] * FJC_POW(FJC_FABS(e), c->alpha[i]) * sgn(e) + z[i + 1];
        target = v[i];
    }
    v[n] = -c->lam0L * sgn(z[n] - target);
    if (c->scheme == FJC_LEVANT_TAYLOR) {
        /* z_i <- z_i + tau v_i + sum_{s=2}^{n-i} tau^s/s! z_{i+s} (uses the old z: go upwards) */
        for (int i = 0; i <= n; ++i) {
            fjc_real acc = z[i] + tau * v[i];
            for (int k = 2; i + k <= n; ++k) acc += c->taylor[k] * z[i + k];
            z[i] = acc;
        }
    } else {
        for (int i = 0; i <= n; ++i) z[i] += tau * v[i];
    }
}

static void linear_step(const fjc_diff_coeffs *c, fjc_diff_state *s, fjc_real f, fjc_real *y) {
    const int n = c->order;
    fjc_real *g = s->z, *prev = s->prev;
    g[0] = f;
    for (int i = 1; i <= n; ++i) {
        const fjc_real raw = (g[i - 1] - prev[i - 1]) / c->tau;
        prev[i - 1] = g[i - 1];
        g[i] += c->a_lp * (raw - g[i]);
    }
    for (int i = 0; i <= n; ++i) y[i] = g[i];
}

void fjc_diff_step(const fjc_diff_coeffs *c, fjc_diff_state *s, fjc_real f, fjc_real *y) {
    const int n = c->order;
    if (!s->started) {
        /* first sample: z = (f, 0, ..., 0) */
        s->started = 1;
        for (int i = 0; i < FJC_DIFF_NS; ++i) s->z[i] = s->prev[i] = FJC_R(0.0);
        s->z[0] = f;
        s->prev[0] = f;
        for (int i = 0; i <= n; ++i) y[i] = s->z[i];
        return;
    }
    if (c->kind == FJC_DIFF_LINEAR) {
        linear_step(c, s, f, y);
    } else if (c->scheme == FJC_LEVANT_IMPLICIT) {
        levant_implicit(c, s, f, y);
    } else {
        levant_explicit(c, s, f, y);
    }
}
