/* Environment I/O (fj_env.h, docs/envs.md §6): actions written where the engine reads a command, every run advanced
 * (its batch's lanes by fj_batch_step, the others by fj_step), channels read from fj_data and fj_sense_now into the
 * observation, the reward and the episode's end. No physics and no control law here: only copies, differences and
 * norms of what the engine computed. */
#include "fj_env.h"
#include "fj_base_impl.h"
#include "fj_drive_external.h"
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

_Static_assert(FJ_ENV_MAX_ACT == FJ_MAX_JOINTS, "a residual action per joint");

/* ------------------------------------------------------------------ the seeded generators (splitmix64) */
static uint64_t next_u64(uint64_t *s) {
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
static double uniform01(uint64_t *s) { return (double)(next_u64(s) >> 11) * 0x1.0p-53; }
static double normal(uint64_t *s) {
    /* Box-Muller, one value per call (the other is dropped: simple, and the stream stays one draw per use) */
    double u1 = uniform01(s);
    const double u2 = uniform01(s);
    if (u1 < 0x1.0p-60) u1 = 0x1.0p-60;
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}
static int64_t hold_steps(const fj_env_ref *r, uint64_t *s) {
    const uint64_t span = (uint64_t)(r->h_hi - r->h_lo) + 1u;
    return r->h_lo + (int64_t)(next_u64(s) % span);
}
static double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

static void ref_start(const fj_env_spec *s, fj_env_run *r) {
    r->rng = r->seed ^ 0x5DEECE66Dull;
    for (int c = 0; c < s->n_ref; ++c) {
        const fj_env_ref *g = &s->ref[c];
        r->ref[c] = g->lo + (g->hi - g->lo) * uniform01(&r->rng);
        r->ref_hold[c] = g->kind == FJ_ENV_REF_STEPS ? hold_steps(g, &r->rng) : 0;
    }
}
static void ref_advance(const fj_env_spec *s, fj_env_run *r) {
    for (int c = 0; c < s->n_ref; ++c) {
        const fj_env_ref *g = &s->ref[c];
        if (g->kind == FJ_ENV_REF_STEPS) {
            if (--r->ref_hold[c] <= 0) {
                r->ref[c] = g->lo + (g->hi - g->lo) * uniform01(&r->rng);
                r->ref_hold[c] = hold_steps(g, &r->rng);
            }
        } else if (g->kind == FJ_ENV_REF_OU) {
            const double mu = 0.5 * (g->lo + g->hi);
            r->ref[c] = clampd(mu + g->a * (r->ref[c] - mu) + g->b * normal(&r->rng), g->lo, g->hi);
        }
    }
}

void fj_env_ref_preview(const fj_env_spec *s, uint64_t seed, int64_t steps, double *out) {
    fj_env_run r;
    memset(&r, 0, sizeof r);
    r.seed = seed;
    ref_start(s, &r);
    for (int64_t k = 0; k < steps; ++k) {
        for (int c = 0; c < s->n_ref; ++c) out[k * s->n_ref + c] = r.ref[c];
        ref_advance(s, &r);
    }
}

/* ------------------------------------------------------------------ the spec */
static fj_status bad(fj_error *err, const char *what, int i, const char *field, const char *range, double v) {
    char f[80];
    if (i >= 0) snprintf(f, sizeof f, "%s[%d].%s", what, i, field);
    else snprintf(f, sizeof f, "%s", what);
    return fj_err_set(err, f, range, v);
}

fj_status fj_env_check(const fj_env_spec *s, fj_error *err) {
    fj_error tmp;
    if (!err) err = &tmp;
    if (!s) return fj_err_set(err, "spec (NULL)", NULL, 0.0);
    if (s->n_act < 0 || s->n_act > FJ_ENV_MAX_ACT)
        return bad(err, "n_act", -1, "", "0 .. 12", s->n_act);
    if (s->n_chan < 0 || s->n_chan > FJ_ENV_MAX_CHAN)
        return bad(err, "n_chan", -1, "", "0 .. 128", s->n_chan);
    if (s->n_obs < 1 || s->n_obs > s->n_chan) return bad(err, "n_obs", -1, "", "1 .. n_chan", s->n_obs);
    if (s->n_terms < 0 || s->n_terms > FJ_ENV_MAX_TERMS)
        return bad(err, "n_terms", -1, "", "0 .. 40", s->n_terms);
    if (s->n_limits < 0 || s->n_limits > FJ_ENV_MAX_LIMITS)
        return bad(err, "n_limits", -1, "", "0 .. 48", s->n_limits);
    if (s->n_ref < 0 || s->n_ref > FJ_ENV_MAX_REF) return bad(err, "n_ref", -1, "", "0 .. 4", s->n_ref);
    if (s->samples < 1) return bad(err, "samples", -1, "", ">= 1", (double)s->samples);
    if (s->max_steps < 0) return bad(err, "max_steps", -1, "", ">= 0", (double)s->max_steps);
    if (!(s->T_step > 0.0) || !isfinite(s->T_step)) return bad(err, "T_step", -1, "", "a finite number > 0", s->T_step);
    if (!isfinite(s->r_end)) return bad(err, "r_end", -1, "", "a finite number", s->r_end);
    for (int i = 0; i < s->n_act; ++i) {
        const fj_env_act *a = &s->act[i];
        if (a->kind < FJ_ENV_ACT_U_D || a->kind > FJ_ENV_ACT_RESIDUAL)
            return bad(err, "act", i, "kind", "0 .. 4", a->kind);
        if (a->j < 0 || a->j >= FJ_MAX_JOINTS) return bad(err, "act", i, "j", "a joint", a->j);
        if (a->kind == FJ_ENV_ACT_DUTY && (a->index < 0 || a->index > 2))
            return bad(err, "act", i, "index", "0 .. 2", a->index);
        if (a->ref_col < -1 || a->ref_col >= s->n_ref) return bad(err, "act", i, "ref_col", "-1 .. n_ref - 1", a->ref_col);
        if (!isfinite(a->scale) || !isfinite(a->offset))
            return bad(err, "act", i, isfinite(a->scale) ? "offset" : "scale", "a finite number",
                       isfinite(a->scale) ? a->offset : a->scale);
    }
    for (int i = 0; i < s->n_chan; ++i) {
        const fj_env_chan *c = &s->chan[i];
        switch (c->src) {
        case FJ_ENV_SRC_DATA:
            if (c->at < 0 || c->at + 8 > (int64_t)sizeof(fj_data) || c->at % 8)
                return bad(err, "chan", i, "at", "an 8-aligned offset of a double in fj_data", (double)c->at);
            break;
        case FJ_ENV_SRC_MEAS:
            if (c->at < 0 || c->at + 8 > (int64_t)sizeof(fjc_meas) || c->at % 8)
                return bad(err, "chan", i, "at", "an 8-aligned offset of a double in fjc_meas", (double)c->at);
            if (c->j < 0 || c->j >= FJ_MAX_JOINTS) return bad(err, "chan", i, "j", "a joint", c->j);
            break;
        case FJ_ENV_SRC_MOTION:
            if (c->at < 0 || c->at > 2) return bad(err, "chan", i, "at", "0 .. 2", (double)c->at);
            if (c->j < 0 || c->j >= FJ_MAX_JOINTS) return bad(err, "chan", i, "j", "a joint", c->j);
            break;
        case FJ_ENV_SRC_REF:
            if (c->at < 0 || c->at >= s->n_ref) return bad(err, "chan", i, "at", "0 .. n_ref - 1", (double)c->at);
            break;
        case FJ_ENV_SRC_ACT:
            if (c->at < 0 || c->at >= s->n_act) return bad(err, "chan", i, "at", "0 .. n_act - 1", (double)c->at);
            break;
        case FJ_ENV_SRC_NORM2:
        case FJ_ENV_SRC_DIFF:
            if (c->b < 0 || c->b >= i) return bad(err, "chan", i, "b", "an earlier channel", c->b);
            /* fall through */
        case FJ_ENV_SRC_RATE:
            if (c->a < 0 || c->a >= i) return bad(err, "chan", i, "a", "an earlier channel", c->a);
            if (c->src == FJ_ENV_SRC_RATE && s->chan[c->a].src != FJ_ENV_SRC_DATA)
                return bad(err, "chan", i, "a", "a DATA channel", c->a);
            break;
        default: return bad(err, "chan", i, "src", "0 .. 7", c->src);
        }
        if (!(c->lo <= c->hi)) return bad(err, "chan", i, "lo", "<= hi", c->lo);
    }
    for (int i = 0; i < s->n_terms; ++i) {
        const fj_env_term *t = &s->term[i];
        if (t->kind != FJ_ENV_TERM_ABS && t->kind != FJ_ENV_TERM_SQ) return bad(err, "term", i, "kind", "0, 1", t->kind);
        if (t->a < 0 || t->a >= s->n_chan) return bad(err, "term", i, "a", "a channel", t->a);
        if (t->b < -1 || t->b >= s->n_chan) return bad(err, "term", i, "b", "-1 or a channel", t->b);
        if (!isfinite(t->w)) return bad(err, "term", i, "w", "a finite number", t->w);
    }
    for (int i = 0; i < s->n_limits; ++i) {
        const fj_env_limit *l = &s->limit[i];
        if (l->c < 0 || l->c >= s->n_chan) return bad(err, "limit", i, "c", "a channel", l->c);
        if (!(l->lo <= l->hi)) return bad(err, "limit", i, "lo", "<= hi", l->lo);
    }
    for (int i = 0; i < s->n_ref; ++i) {
        const fj_env_ref *r = &s->ref[i];
        if (r->kind < FJ_ENV_REF_CONST || r->kind > FJ_ENV_REF_OU) return bad(err, "ref", i, "kind", "0 .. 2", r->kind);
        if (!isfinite(r->lo) || !isfinite(r->hi) || !(r->lo <= r->hi))
            return bad(err, "ref", i, "lo", "finite, <= hi", r->lo);
        if (r->kind == FJ_ENV_REF_STEPS && (r->h_lo < 1 || r->h_hi < r->h_lo))
            return bad(err, "ref", i, r->h_lo < 1 ? "h_lo" : "h_hi", r->h_lo < 1 ? ">= 1" : ">= h_lo",
                       (double)(r->h_lo < 1 ? r->h_lo : r->h_hi));
        if (r->kind == FJ_ENV_REF_OU && (!(r->a >= 0.0 && r->a <= 1.0) || !(r->b >= 0.0) || !isfinite(r->b)))
            return bad(err, "ref", i, r->a >= 0.0 && r->a <= 1.0 ? "b" : "a",
                       r->a >= 0.0 && r->a <= 1.0 ? "a finite number >= 0" : "0 .. 1",
                       r->a >= 0.0 && r->a <= 1.0 ? r->b : r->a);
    }
    return FJ_OK;
}

/* ------------------------------------------------------------------ runs */
static fj_status refuse(fj_env_set *e, int code, int run, int index, double value, const char *field) {
    e->e = code, e->e_run = run, e->e_index = index, e->e_value = value;
    if (field) fj_err_set(&e->err, field, NULL, value);
    return FJ_EARG;
}

/* Is run r fit for the spec: initialised, its joints there, its drives the kinds the actions write? */
static fj_status check_run(const fj_env_spec *s, fj_env_set *e, int r) {
    const fj_env_run *u = &e->run[r];
    char f[96];
    if (!u->m || !u->d || !u->x0 || u->m->magic != FJ_MAGIC)
        return refuse(e, FJ_ENV_E_SPEC, r, -1, 0.0, "run (model, data or x0 missing, or the model not initialised)");
    if (u->b && (u->lane < 0 || u->lane >= u->b->n_lanes || u->b->m[u->lane] != u->m || u->b->d[u->lane] != u->d))
        return refuse(e, FJ_ENV_E_SPEC, r, -1, u->lane, "run.lane (not this run's lane of run.b)");
    static const char *const want[] = {"external_dq", "external_dq", "external_duty", NULL, NULL};
    for (int i = 0; i < s->n_act; ++i) {
        const fj_env_act *a = &s->act[i];
        if (a->j >= u->m->n) {
            snprintf(f, sizeof f, "act[%d].j (the model has %d joints)", i, u->m->n);
            return refuse(e, FJ_ENV_E_SPEC, r, i, a->j, f);
        }
        if (a->kind == FJ_ENV_ACT_RESIDUAL && u->m->outer.kind == FJ_OUTER_NONE) {
            snprintf(f, sizeof f, "act[%d] (a residual torque needs an outer loop; the model has none)", i);
            return refuse(e, FJ_ENV_E_SPEC, r, i, a->kind, f);
        }
        if (want[a->kind] && u->m->drive[a->j].kind != fj_drive_find(want[a->kind])) {
            snprintf(f, sizeof f, "act[%d] (joint %d's drive must be %s)", i, a->j, want[a->kind]);
            return refuse(e, FJ_ENV_E_SPEC, r, i, u->m->drive[a->j].kind, f);
        }
    }
    for (int i = 0; i < s->n_chan; ++i) {
        const int src = s->chan[i].src;
        if ((src == FJ_ENV_SRC_MEAS || src == FJ_ENV_SRC_MOTION) && s->chan[i].j >= u->m->n) {
            snprintf(f, sizeof f, "chan[%d].j (the model has %d joints)", i, u->m->n);
            return refuse(e, FJ_ENV_E_SPEC, r, i, s->chan[i].j, f);
        }
        if (src == FJ_ENV_SRC_MOTION && u->m->outer.kind == FJ_OUTER_NONE) {
            snprintf(f, sizeof f, "chan[%d] (a motion channel needs an outer loop; the model has none)", i);
            return refuse(e, FJ_ENV_E_SPEC, r, i, src, f);
        }
    }
    return FJ_OK;
}

static int has_meas(const fj_env_spec *s) {
    for (int i = 0; i < s->n_chan; ++i)
        if (s->chan[i].src == FJ_ENV_SRC_MEAS) return 1;
    return 0;
}

/* The channels of run u now; `ref` the reference column values the REF channels take. */
static void channels(const fj_env_spec *s, fj_env_run *u, const fjc_meas *meas, const double *ref, int fresh) {
    const char *d = (const char *)u->d;
    double *c = u->chan;
    for (int i = 0; i < s->n_chan; ++i) {
        const fj_env_chan *h = &s->chan[i];
        double v = 0.0;
        switch (h->src) {
        case FJ_ENV_SRC_DATA: memcpy(&v, d + h->at, sizeof v); break;
        case FJ_ENV_SRC_MEAS: memcpy(&v, (const char *)&meas[h->j] + h->at, sizeof v); break;
        case FJ_ENV_SRC_REF: v = ref[h->at]; break;
        case FJ_ENV_SRC_ACT: v = u->act[h->at]; break;
        case FJ_ENV_SRC_NORM2: v = sqrt(c[h->a] * c[h->a] + c[h->b] * c[h->b]); break;
        case FJ_ENV_SRC_DIFF: v = c[h->a] - c[h->b]; break;
        case FJ_ENV_SRC_RATE: v = fresh ? 0.0 : (c[h->a] - u->start[h->a]) / s->T_step; break;
        case FJ_ENV_SRC_MOTION: {
            double m3[3][FJ_MAX_JOINTS];
            fj_outer_motion(&u->m->outer, u->m->n, (double)u->d->k * u->m->T_s, m3[0], m3[1], m3[2]);
            v = m3[h->at][h->j];
            break;
        }
        default: break;
        }
        c[i] = v;
    }
}

static void write_obs(const fj_env_spec *s, fj_env_run *u, double *row) {
    for (int i = 0; i < s->n_obs; ++i) {
        const double v = u->chan[i], lo = s->chan[i].lo, hi = s->chan[i].hi;
        const double w = v < lo ? lo : (v > hi ? hi : v);
        if (w != v || v != v) ++u->n_obs_clipped;
        row[i] = v != v ? 0.5 * (lo + hi) : w;
    }
}

static fj_status sense(fj_env_run *u, fjc_meas *meas, int need) {
    if (!need) return FJ_OK;
    return fj_sense_now(u->m, u->d, meas, FJ_MAX_JOINTS);
}

/* Reset run r (its data and, for a lane, its status in the batch; the generators; the counters) and write its
 * observation row. */
static fj_status reset_one(const fj_env_spec *s, fj_env_set *e, int r, double *row) {
    fj_env_run *u = &e->run[r];
    fj_status st = check_run(s, e, r);
    if (st != FJ_OK) return st;
    st = fj_data_reset(u->m, u->d, u->x0, 6 * u->m->n);
    if (st != FJ_OK) {
        e->err = u->d->err;
        return refuse(e, FJ_ENV_E_ENGINE, r, -1, st, NULL);
    }
    if (u->b) {
        st = fj_batch_reset(u->b, 1u << u->lane, NULL, 0);
        if (st != FJ_OK) {
            e->err = u->b->err;
            return refuse(e, FJ_ENV_E_ENGINE, r, -1, st, NULL);
        }
    }
    u->ready = 1;
    u->steps = 0;
    u->done = FJ_ENV_RUNNING;
    u->why = -1;
    u->n_act_clipped = u->n_obs_clipped = 0;
    u->ret = 0.0;
    memset(u->act, 0, sizeof u->act);
    ref_start(s, u);
    fjc_meas meas[FJ_MAX_JOINTS];
    st = sense(u, meas, has_meas(s));
    if (st != FJ_OK) {
        e->err = u->d->err;
        return refuse(e, FJ_ENV_E_ENGINE, r, -1, st, NULL);
    }
    channels(s, u, meas, u->ref, 1);
    write_obs(s, u, row);
    return FJ_OK;
}

static int valid_set(const fj_env_spec *s, fj_env_set *e) {
    if (!e || !e->run || e->n_runs < 0) return 0;
    memset(&e->err, 0, sizeof e->err);
    e->e = FJ_ENV_E_NONE, e->e_run = e->e_index = -1, e->e_value = 0.0;
    const fj_status st = fj_env_check(s, &e->err);
    if (st != FJ_OK) {
        e->e = FJ_ENV_E_SPEC;
        return 0;
    }
    return 1;
}

fj_status fj_env_reset(const fj_env_spec *s, fj_env_set *e, const uint8_t *mask, double *obs) {
    if (!valid_set(s, e) || !obs) return FJ_EARG;
    for (int r = 0; r < e->n_runs; ++r) {
        if (mask && !mask[r]) continue;
        const fj_status st = reset_one(s, e, r, obs + (size_t)r * (size_t)s->n_obs);
        if (st != FJ_OK) return st;
    }
    return FJ_OK;
}

/* The action element i of run r, checked: 0 and *out set, or an error code. */
static int action(const fj_env_spec *s, double a, double *out) {
    if (!isfinite(a)) return FJ_ENV_E_ACT_NONFINITE;
    if (a < -1.0 || a > 1.0) {
        if (!s->clip) return FJ_ENV_E_ACT_RANGE;
        a = a < -1.0 ? -1.0 : 1.0;
    }
    *out = a;
    return 0;
}

static void apply(const fj_env_spec *s, fj_env_run *u, const double *a) {
    for (int i = 0; i < s->n_act; ++i) {
        const fj_env_act *k = &s->act[i];
        double v = a[i];
        if (v < -1.0 || v > 1.0) {
            v = v < -1.0 ? -1.0 : 1.0;
            ++u->n_act_clipped;
        }
        u->act[i] = v;
        double val = k->offset + k->scale * v + (k->ref_col >= 0 ? u->ref[k->ref_col] : 0.0);
        fj_drive_external_state *x = (fj_drive_external_state *)(void *)&u->d->drive[k->j];
        switch (k->kind) {
        case FJ_ENV_ACT_U_D: x->u_d = val; break;
        case FJ_ENV_ACT_U_Q: x->u_q = val; break;
        case FJ_ENV_ACT_DUTY: x->duty[k->index] = val < 0.0 ? 0.0 : (val > 1.0 ? 1.0 : val); break;
        case FJ_ENV_ACT_TAU_D:
            u->m->ref[k->j].kind = FJ_REF_EXTERNAL;
            u->d->ref_ext[k->j].tau_d = val;
            u->d->ref_ext[k->j].tau_d_dot = u->d->ref_ext[k->j].tau_d_ddot = u->d->ref_ext[k->j].tau_d_dddot = 0.0;
            break;
        case FJ_ENV_ACT_RESIDUAL: u->d->outer.tau_res[k->j] = val; break;
        default: break;
        }
    }
}

fj_status fj_env_step(const fj_env_spec *s, fj_env_set *e, const double *act, const uint8_t *reset, double *obs,
                      double *rew, uint8_t *term, uint8_t *trunc) {
    if (!valid_set(s, e) || !obs || !rew || !term || !trunc || (s->n_act > 0 && !act)) return FJ_EARG;
    const int n_act = s->n_act;
    e->n_ended = 0;
    /* 1. refuse before changing anything */
    for (int r = 0; r < e->n_runs; ++r) {
        if (reset && reset[r]) continue;
        const fj_env_run *u = &e->run[r];
        if (!u->ready) return refuse(e, FJ_ENV_E_NOT_READY, r, -1, 0.0, "run (never reset: call reset first)");
        if (u->done != FJ_ENV_RUNNING)
            return refuse(e, FJ_ENV_E_ENDED, r, -1, u->done, "run (its episode ended: reset it before stepping it)");
        for (int i = 0; i < n_act; ++i) {
            double v;
            const int c = action(s, act[(size_t)r * (size_t)n_act + (size_t)i], &v);
            if (c) return refuse(e, c, r, i, act[(size_t)r * (size_t)n_act + (size_t)i], NULL);
        }
    }
    /* 2. the actions, and the channel values at the step's start (RATE) */
    for (int r = 0; r < e->n_runs; ++r) {
        if (reset && reset[r]) continue;
        fj_env_run *u = &e->run[r];
        memcpy(u->start, u->chan, sizeof u->start);
        apply(s, u, act + (size_t)r * (size_t)n_act);
    }
    /* 3. advance: the batches (every lane of them: a lane reset in this call is reset after it), then the scalar
     * runs */
    for (int k = 0; k < e->n_batches; ++k) {
        const fj_status st = fj_batch_step(e->batch[k], s->samples);
        if (st != FJ_OK && st != FJ_ENONFINITE) {
            e->err = e->batch[k]->err;
            return refuse(e, FJ_ENV_E_ENGINE, -1, k, st, NULL);
        }
    }
    const int meas_needed = has_meas(s);
    for (int r = 0; r < e->n_runs; ++r) {
        fj_env_run *u = &e->run[r];
        double *row = obs + (size_t)r * (size_t)s->n_obs;
        if (reset && reset[r]) {
            const fj_status st = reset_one(s, e, r, row);
            if (st != FJ_OK) return st;
            rew[r] = 0.0, term[r] = trunc[r] = 0;
            continue;
        }
        int diverged;
        if (u->b) {
            diverged = u->b->status[u->lane] != FJ_OK;
        } else {
            const fj_status st = fj_step(u->m, u->d, s->samples);
            if (st != FJ_OK && st != FJ_ENONFINITE) {
                e->err = u->d->err;
                return refuse(e, FJ_ENV_E_ENGINE, r, -1, st, NULL);
            }
            diverged = st == FJ_ENONFINITE;
        }
        ++u->steps;
        double reward = 0.0;
        term[r] = trunc[r] = 0;
        fjc_meas meas[FJ_MAX_JOINTS];
        if (!diverged && sense(u, meas, meas_needed) != FJ_OK) diverged = 1;
        if (diverged) {
            u->done = FJ_ENV_TERMINATED, u->why = FJ_ENV_DIVERGED;
            reward = s->r_end;
            term[r] = 1;
            for (int i = 0; i < s->n_obs; ++i) row[i] = clampd(u->chan[i], s->chan[i].lo, s->chan[i].hi);
        } else {
            /* the reward and the limits against this step's reference; the observation with the next one */
            channels(s, u, meas, u->ref, 0);
            for (int i = 0; i < s->n_terms; ++i) {
                const fj_env_term *t = &s->term[i];
                const double x = u->chan[t->a] - (t->b >= 0 ? u->chan[t->b] : 0.0);
                reward += t->w * (t->kind == FJ_ENV_TERM_SQ ? x * x : fabs(x));
            }
            for (int i = 0; i < s->n_limits; ++i) {
                const double v = u->chan[s->limit[i].c];
                if (!(v >= s->limit[i].lo && v <= s->limit[i].hi)) {
                    u->done = FJ_ENV_TERMINATED, u->why = i;
                    term[r] = 1;
                    reward += s->r_end;
                    break;
                }
            }
            if (!term[r] && s->max_steps > 0 && u->steps >= s->max_steps) {
                u->done = FJ_ENV_TRUNCATED;
                trunc[r] = 1;
            }
            ref_advance(s, u);
            if (s->n_ref) {
                /* the RATE channels' start stays; recompute with the next reference */
                channels(s, u, meas, u->ref, 0);
            }
            write_obs(s, u, row);
        }
        u->ret += reward;
        rew[r] = reward;
        e->n_ended += term[r] | trunc[r];
    }
    return FJ_OK;
}

int64_t fj_env_sizeof(int which) {
    switch (which) {
    case 0: return (int64_t)sizeof(fj_env_spec);
    case 1: return (int64_t)sizeof(fj_env_run);
    case 2: return (int64_t)sizeof(fj_env_set);
    default: return -1;
    }
}
