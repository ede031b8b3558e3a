/* A structured fuzzer of the C API (docs/fuzzing.md): valid models of every drive, inverter and reference family,
 * then random values written into their scalar fields (kinds, sizes, parameters, settings, sensing, the data's
 * record bookkeeping), either before fj_model_init (it must refuse or accept) or after a successful one (the caller
 * changing the model between calls: every entry point must refuse or run). Built with AddressSanitizer and
 * UndefinedBehaviorSanitizer by tests/test_fuzz.py, so an out-of-bounds access, a signed overflow or a division by
 * zero aborts the program; the program itself checks that every status is one of fj_status and every error message
 * is a terminated string. Pointers are never fuzzed: the tables a model points to are the caller's, and a size
 * written into the model is either one the table has or one the API must refuse (< 1, or beyond
 * FJ_TABLE_MAX_ROWS).
 *
 *   usage: fuzz_c_api [iterations = 20000] [seed = 1]
 * Prints one line of counts per outcome and exits 0; a sanitizer report exits non-zero. */
#include "fj.h"
#include "fj_paper_model.h"
#include "fj_drive_foc.h"
#include "fj_drive_open.h"
#include "fjc_pwm.h"
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static uint64_t rng_state;
static uint64_t rnd(void) {
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}
static int rint_below(int n) { return (int)(rnd() % (uint64_t)n); }

static double rdouble(double keep) {
    static const double special[] = {0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e-300, -1e-300, 1e300, -1e300, 1e6, 1e-6,
                                     DBL_MAX, -DBL_MAX, DBL_MIN, 4.9e-324, 1e15, 12.0, 13.0, 1e-9};
    switch (rint_below(6)) {
    case 0: return NAN;
    case 1: return rint_below(2) ? INFINITY : -INFINITY;
    case 2: return special[rint_below((int)(sizeof special / sizeof special[0]))];
    case 3: return keep * (1.0 + 0.5 * ((double)(rnd() >> 11) / 9007199254740992.0 - 0.5));
    case 4: return -keep;
    default: return ldexp((double)(rnd() >> 11) / 9007199254740992.0 - 0.5, rint_below(80) - 40);
    }
}
static int64_t rint64(int64_t keep) {
    static const int64_t special[] = {0, -1, 1, 2, 3, 7, 8, 12, 13, 1000, 1001, INT_MAX, INT_MIN, INT64_MAX,
                                      INT64_MIN, (int64_t)1 << 40, ((int64_t)1 << 40) + 1, (int64_t)1 << 62};
    switch (rint_below(3)) {
    case 0: return special[rint_below((int)(sizeof special / sizeof special[0]))];
    case 1: return keep + rint_below(5) - 2;
    default: return (int64_t)rnd();
    }
}

/* the fields a caller can set: a double, an int, an int64 (a table's row count: its table has `rows` rows) */
typedef struct {
    int type; /* 0 double, 1 int, 2 int64 row count, 3 int64, 4 int64 buffer capacity */
    void *p;
    int64_t rows;
} field;
static field fields[4096];
static int n_fields;
static void fd(double *p) { fields[n_fields++] = (field){0, p, 0}; }
static void fi(int *p) { fields[n_fields++] = (field){1, p, 0}; }
static void frows(int64_t *p, int64_t rows) { fields[n_fields++] = (field){2, p, rows}; }
static void fi64(int64_t *p) { fields[n_fields++] = (field){3, p, 0}; }

static void mutate(const field *f) {
    switch (f->type) {
    case 0: *(double *)f->p = rdouble(*(double *)f->p); break;
    case 1: *(int *)f->p = (int)rint64(*(int *)f->p); break;
    case 2: { /* a row count the table has, or one the API must refuse */
        int64_t v = rint64(f->rows);
        if (v >= 0 && v <= FJ_TABLE_MAX_ROWS && v > f->rows) v = f->rows;
        *(int64_t *)f->p = v;
        break;
    }
    case 3: *(int64_t *)f->p = rint64(*(int64_t *)f->p); break;
    default: { /* the capacity of the caller's buffer: the rows it has, or a value the API must refuse (< 0) */
        int64_t v = rint64(f->rows);
        *(int64_t *)f->p = v > f->rows ? f->rows : v;
        break;
    }
    }
}

/* tables the models point to (the caller's): rows (t, v0, v1, v2) */
static double ref_table[4 * 64], open_table[4 * 8];

/* a valid model of family `fam`: 0 DSMC on the planar arm, 1 FOC on exact PWM with sensor models, 2 open_dq with a
 * table and a table reference, 3 averaged-PWM open_pwm, 4 SME with the planar arm on the n-joint path */
static void model_of(int fam, fj_model *m) {
    fj_paper_model(m, fam == 4 ? "sme" : "dsmc");
    for (int j = 0; j < 2; ++j) {
        m->ref[j].kind = FJ_REF_SINE;
        m->ref[j].a = 10.0;
        m->ref[j].b = 4.0;
        m->plant.inverter[j].loss.V0 = 1.0;
        m->plant.inverter[j].loss.r_on = 0.01;
        m->plant.inverter[j].loss.E_sw = 1e-3;
        m->plant.inverter[j].loss.U_ref = 300.0;
        m->plant.inverter[j].loss.I_ref = 50.0;
    }
    if (fam == 1) {
        for (int j = 0; j < 2; ++j) {
            fjc_pd_params pd;
            memcpy(&pd, &m->drive[j].p, sizeof pd);
            fj_foc_drive_params *f = (fj_foc_drive_params *)&m->drive[j].p;
            memset(f, 0, sizeof *f);
            m->drive[j].kind = fj_drive_find("foc");
            fj_inverter *inv = &m->plant.inverter[j];
            inv->kind = FJ_INV_PWM;
            inv->f_pwm = 20000.0;
            inv->updates = 2;
            inv->dead_time = 1e-6;
            f->modulation = FJC_MOD_SVPWM;
            f->dt_comp = 1;
            f->outer = FJ_FOC_OUTER_PD;
            f->pd = pd;
            f->foc.R = m->plant.joint[j].R;
            f->foc.L = m->plant.joint[j].L;
            f->foc.lambda0 = m->plant.joint[j].lambda0;
            f->foc.bandwidth = 2000.0 * M_PI;
            fj_sensing *s = &m->sensing[j];
            s->kind = FJ_SENSE_MODEL;
            s->seed = 7;
            s->torque = FJ_TORQUE_SENSOR;
            s->tau_std = 0.01;
            s->current = FJ_CURRENT_PHASE;
            s->i_std = 0.01;
            s->i_range = 100.0;
            s->i_bits = 12;
            s->angle = FJ_ANGLE_ENCODER;
            s->motor_bits = 16;
            s->deriv = FJ_DERIV_LEVANT;
            s->diff.order = 2;
            s->diff.L = 1e9;
        }
    } else if (fam == 2) {
        for (int i = 0; i < 8; ++i) {
            open_table[4 * i] = 1e-4 * i;
            open_table[4 * i + 1] = 5.0 * i;
            open_table[4 * i + 2] = 20.0 - i;
            open_table[4 * i + 3] = 0.0;
        }
        for (int i = 0; i < 64; ++i)
            for (int k = 0; k < 4; ++k) ref_table[4 * i + k] = sin(0.1 * i + k);
        for (int j = 0; j < 2; ++j) {
            m->drive[j].kind = fj_drive_find("open_dq");
            fj_open_params *op = (fj_open_params *)&m->drive[j].p;
            op->table = open_table;
            op->n_table = 8;
            m->ref[j].kind = FJ_REF_TABLE;
            m->ref[j].table = ref_table;
            m->ref[j].n_table = 64;
            m->ref[j].t0 = 0.0;
            m->ref[j].dt = 1e-5;
        }
    } else if (fam == 3) {
        for (int j = 0; j < 2; ++j) {
            m->drive[j].kind = fj_drive_find("open_pwm");
            fj_open_pwm_params *p = (fj_open_pwm_params *)&m->drive[j].p;
            memset(p, 0, sizeof *p);
            p->u_q = 30.0;
            p->modulation = FJC_MOD_SINE;
            p->dt_comp = 1;
            fj_inverter *inv = &m->plant.inverter[j];
            inv->kind = FJ_INV_PWM_AVERAGED;
            inv->f_pwm = 20000.0;
            inv->updates = 2;
            inv->dead_time = 2e-6;
        }
        m->T_s = 25e-6;
    } else if (fam == 4) {
        m->path = FJ_PATH_GENERIC;
    }
}

/* every scalar field a caller sets, of model m and data d */
static void list_fields(fj_model *m, fj_data *d, int fam) {
    n_fields = 0;
    fd(&m->T_s);
    fi(&m->n_sub);
    fi64(&m->record_every);
    fd(&m->t_steady);
    fi(&m->path);
    fi(&m->plant.n);
    fj_arm *a = &m->plant.arm;
    fi(&a->kind);
    fi(&a->n);
    fd(&a->M1), fd(&a->M2), fd(&a->L1), fd(&a->L2), fd(&a->g), fd(&a->eps_c);
    fi(&a->algo);
    for (int j = 0; j < 3; ++j) {
        fd(&a->k_v[j]), fd(&a->k_c[j]);
        fj_joint *jp = &m->plant.joint[j];
        fd(&jp->k), fd(&jp->d), fd(&jp->J), fd(&jp->gamma), fd(&jp->k_omega), fd(&jp->R), fd(&jp->L);
        fd(&jp->lambda0), fd(&jp->P), fd(&jp->theta_e0);
        fj_inverter *inv = &m->plant.inverter[j];
        fi(&inv->kind), fd(&inv->U0), fd(&inv->f_pwm), fi(&inv->updates), fd(&inv->dead_time);
        fd(&inv->loss.V0), fd(&inv->loss.r_on), fd(&inv->loss.E_sw), fd(&inv->loss.U_ref), fd(&inv->loss.I_ref);
        fi(&m->drive[j].kind);
        fj_ref *r = &m->ref[j];
        fi(&r->kind), fd(&r->a), fd(&r->b), fd(&r->c), fd(&r->d), fd(&r->t0), fd(&r->dt);
        frows(&r->n_table, r->table ? 64 : 0);
        fj_sensing *s = &m->sensing[j];
        fi(&s->kind), fi(&s->torque), fd(&s->tau_std), fd(&s->tau_bias), fd(&s->tau_res), fi(&s->link_bits);
        fi(&s->motor_bits), fi(&s->current), fd(&s->i_std), fd(&s->i_range), fi(&s->i_bits), fi(&s->angle);
        fi(&s->delay), fi(&s->deriv), fi(&s->diff.order), fi(&s->diff.scheme), fd(&s->diff.L), fd(&s->diff.T_f);
        fd(&s->i_gain[0]), fd(&s->i_offset[1]);
        /* the drive's parameters: the doubles and ints of its struct (never the open tables' pointer) */
        if (fam == 2) {
            frows(&((fj_open_params *)&m->drive[j].p)->n_table, 8);
        } else if (fam == 1) {
            fj_foc_drive_params *f = (fj_foc_drive_params *)&m->drive[j].p;
            fi(&f->outer), fi(&f->modulation), fi(&f->dt_comp);
            fd(&f->pd.k_p), fd(&f->pd.k_d), fd(&f->pd.i_max), fd(&f->foc.R), fd(&f->foc.L), fd(&f->foc.lambda0);
            fd(&f->foc.bandwidth), fd(&f->foc.u_lim), fd(&f->sme.c0), fd(&f->sme.b_hat);
        } else if (fam == 3) {
            fj_open_pwm_params *p = (fj_open_pwm_params *)&m->drive[j].p;
            fd(&p->u_d), fd(&p->u_q), fd(&p->duty_a), fd(&p->duty_c), fi(&p->modulation), fi(&p->dt_comp);
        } else {
            double *w = m->drive[j].p.w;
            for (int k = 0; k < 9; ++k) fd(&w[k]);
        }
    }
    /* the data's fields a caller may touch between calls */
    fi64(&d->rec_count), fi64(&d->k);
    fields[n_fields++] = (field){4, &d->rec_capacity, 64}; /* the buffer has 64 rows */
    fd(&d->x[0]), fd(&d->x[5]), fd(&d->x[11]);
    fd(&d->ref_ext[0].tau_d), fd(&d->ref_ext[1].tau_d_ddot);
}

static int valid_status(fj_status st) { return st >= FJ_OK && st <= FJ_EINIT; }
static int terminated(const fj_error *e) { return memchr(e->field, '\0', sizeof e->field) != NULL; }

int main(int argc, char **argv) {
    const long iters = argc > 1 ? atol(argv[1]) : 20000;
    rng_state = argc > 2 ? strtoull(argv[2], NULL, 10) : 1;
    static fj_model m;
    static fj_data d;
    static double rec[64 * FJ_NREC * 2];
    const double x0[12] = {-M_PI / 2, 0, 0, 0, -M_PI / 2, 0, 0, 0, 0, 0, 0, 0};
    long counts[2][6] = {{0}}, refused_before = 0, accepted_before = 0;
    for (long it = 0; it < iters; ++it) {
        const int fam = rint_below(5);
        const int after = rint_below(2); /* 0: fuzz before fj_model_init; 1: after it (a model changed later) */
        model_of(fam, &m);
        memset(&d, 0, sizeof d);
        d.rec = rec;
        d.rec_capacity = 64;
        if (after) {
            if (fj_model_init(&m, &d) != FJ_OK || fj_data_reset(&m, &d, x0, 12) != FJ_OK) {
                printf("fuzz_c_api: the valid model of family %d was refused: %s\n", fam, d.err.field);
                return 1;
            }
            fj_step(&m, &d, 3);
        }
        list_fields(&m, &d, fam);
        const int k = 1 + rint_below(3);
        for (int i = 0; i < k; ++i) mutate(&fields[rint_below(n_fields)]);
        if (!after) {
            const fj_status st = fj_model_init(&m, &d);
            if (!valid_status(st) || !terminated(&d.err)) {
                printf("fuzz_c_api: fj_model_init returned %d\n", st);
                return 1;
            }
            if (st != FJ_OK) {
                ++refused_before;
                continue;
            }
            ++accepted_before;
            d.rec = rec;
            d.rec_capacity = 64;
            d.rec_count = 0;
            if (fj_data_reset(&m, &d, x0, 12) != FJ_OK) continue;
        }
        const fj_status st = fj_step(&m, &d, 1 + rint_below(40));
        if (!valid_status(st) || !terminated(&d.err)) {
            printf("fuzz_c_api: fj_step returned %d\n", st);
            return 1;
        }
        counts[after][st]++;
        /* a run that went ahead kept its records inside the buffer it was given */
        if ((st == FJ_OK || st == FJ_ENONFINITE) && (d.rec_count < 0 || d.rec_count > d.rec_capacity ||
                                                     d.rec_capacity > 64)) {
            printf("fuzz_c_api: rec_count = %lld outside the buffer of %lld rows (status %d, case %ld)\n", (long long)d.rec_count, (long long)d.rec_capacity, st, it);
            return 1;
        }
    }
    printf("fuzz_c_api: %ld cases; before init: %ld refused by fj_model_init, %ld accepted -> fj_step ok %ld, "
           "nonfinite %ld, refused %ld; after init: fj_step ok %ld, nonfinite %ld, refused %ld, uninitialised %ld\n",
           iters, refused_before, accepted_before, counts[0][FJ_OK], counts[0][FJ_ENONFINITE], counts[0][FJ_EARG],
           counts[1][FJ_OK], counts[1][FJ_ENONFINITE], counts[1][FJ_EARG], counts[1][FJ_EINIT]);
    return 0;
}
