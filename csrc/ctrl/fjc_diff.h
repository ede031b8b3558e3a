/* Differentiators of a sampled signal (docs/sensing.md §3-4): Levant's robust exact differentiator (three
 * discretizations) and a linear baseline. A differentiator of order n estimates f, f', ..., f^(n) from the
 * samples f_k = f(k T_s). Sources: fjc_diff.c. */
#ifndef FJC_DIFF_H
#define FJC_DIFF_H

#include "fjc.h"

#define FJC_DIFF_MAX_ORDER 5
/* FJC_DIFF_NS = FJC_DIFF_MAX_ORDER + 1 states, FJC_DIFF_NP = FJC_DIFF_MAX_ORDER + 2 polynomial coefficients */
#define FJC_DIFF_NS 6
#define FJC_DIFF_NP 7

typedef enum {
    FJC_DIFF_LEVANT = 1,  /* Levant's robust exact differentiator */
    FJC_DIFF_LINEAR = 2   /* cascaded backward differences with first-order low-pass filters */
} fjc_diff_kind;

/* discretization of the Levant differentiator (docs/sensing.md §4) */
typedef enum {
    FJC_LEVANT_IMPLICIT = 0,  /* implicit Euler with set-valued sign + backward-difference output map (default) */
    FJC_LEVANT_EULER = 1,     /* explicit Euler of the recursive form (reference only: chatters) */
    FJC_LEVANT_TAYLOR = 2     /* explicit Euler + Taylor terms (Livne & Levant 2014) */
} fjc_levant_scheme;

/* params: what the user sets; coeffs: derived and validated by fjc_diff_init; state: zeroed by fjc_diff_reset. */
typedef struct {
    int kind;        /* fjc_diff_kind */
    int order;       /* n, 1 .. FJC_DIFF_MAX_ORDER */
    int scheme;      /* fjc_levant_scheme (Levant only) */
    fjc_real L;      /* Levant: Lipschitz constant of f^(n), i.e. a bound of |f^(n+1)| [unit of f / s^(n+1)] */
    fjc_real T_f;    /* linear: time constant of each first-order low-pass stage [s], >= 0 */
    fjc_real T_s;    /* sample time [s], > 0 */
} fjc_diff_params;

typedef struct {
    int kind, order, scheme;
    fjc_real tau;                               /* T_s */
    fjc_real mu[FJC_DIFF_NS];                   /* recursive gains mu_i = lambda_{n-i} L^(1/(n-i+1)), i < n */
    fjc_real alpha[FJC_DIFF_NS];                /* recursive exponents (n-i)/(n-i+1), i < n */
    fjc_real lam0L;                             /* lambda_0 L (last stage) */
    fjc_real kappa[FJC_DIFF_NS];                /* equivalent non-recursive gains (implicit scheme) */
    fjc_real poly[FJC_DIFF_NP];                 /* implicit: coefficients of h(w), see fjc_diff.c */
    fjc_real thresh;                            /* implicit: tau^(n+1) lambda_0 L */
    fjc_real taylor[FJC_DIFF_NS];               /* tau^s / s! */
    fjc_real out[FJC_DIFF_NS][FJC_DIFF_NS];     /* implicit: output map y = out z */
    fjc_real a_lp;                              /* linear: T_s / (T_f + T_s) */
} fjc_diff_coeffs;

typedef struct {
    fjc_real z[FJC_DIFF_NS];     /* Levant states / linear filter outputs */
    fjc_real prev[FJC_DIFF_NS];  /* linear: previous stage inputs */
    fjc_real w;                  /* implicit: last Newton root (warm start) */
    int started;                 /* the first sample has been taken */
    int64_t n_newton;            /* implicit: Newton iterations so far (diagnostic) */
} fjc_diff_state;

/* FJC_EARG when a parameter is out of range. */
fjc_status fjc_diff_init(const fjc_diff_params *p, fjc_diff_coeffs *c);
void fjc_diff_reset(fjc_diff_state *s);
/* One sample f_k; writes y[0..n] = estimates of f, f', ..., f^(n) at t_k. */
void fjc_diff_step(const fjc_diff_coeffs *c, fjc_diff_state *s, fjc_real f, fjc_real *y);

#endif
