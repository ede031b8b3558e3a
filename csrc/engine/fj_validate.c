/* fj_model_init: validate the whole model and derive what the run needs, layer by layer (the plant, then per joint
 * its sensing, reference, inverter and drive, then the outer loop). Every rejection names the field, its value and
 * the allowed range in d->err. */
#include "fj_engine_impl.h"
#include <stdio.h>
#include <string.h>

/* the ideal joint-torque source (drives/fj_drive_ideal.c): its joint becomes one in the plant */
extern const fj_drive_def fj_drive_ideal;

fj_status fj_model_init(fj_model *m, fj_data *d) {
    if (!m || !d) return FJ_EARG;
    fj_error *err = &d->err;
    memset(err, 0, sizeof *err);
    m->magic = 0;
    d->magic = 0;
    /* plant: arm and joints (the arm's joint count follows the plant's) */
    if (m->plant.n < 1 || m->plant.n > FJ_MAX_JOINTS) {
        char f[48];
        snprintf(f, sizeof f, "n (must be 1 .. FJ_MAX_JOINTS = %d)", FJ_MAX_JOINTS);
        return fj_err_set(err, f, NULL, m->plant.n);
    }
    m->plant.arm.n = m->plant.n;
    fj_status st = fj_plant_init(&m->plant, err);
    if (st != FJ_OK) return st;
    const int n = m->plant.n;
    m->n = n;
    m->nx = (FJ_NX_PER_JOINT + FJ_NE_PER_JOINT) * n;
    /* settings */
    if (!(m->T_s > 0.0 && isfinite(m->T_s))) return fj_err_set(err, "T_s", "a finite number > 0", m->T_s);
    if (m->n_sub < 1 || m->n_sub > 1000) return fj_err_set(err, "n_sub", "1 .. 1000", m->n_sub);
    if (m->record_every < 1) return fj_err_set(err, "record_every", ">= 1", (double)m->record_every);
    if (!isfinite(m->t_steady)) return fj_err_set(err, "t_steady", "a finite number", m->t_steady);
    if (m->path != FJ_PATH_AUTO && m->path != FJ_PATH_GENERIC) return fj_err_set(err, "path", "0 or 1", m->path);
    /* each motor's thermal network (checked by fj_plant_init) stepped over one sample */
    for (int j = 0; j < n; ++j) fj_thermal_init(&m->plant.thermal[j], m->T_s, &m->th_c[j]);
    m->split = 0;
    for (int j = 0; j < n; ++j) {
        if ((st = fj_sensing_check(&m->sensing[j], j, m->T_s, err)) != FJ_OK) return st;
        if ((st = fj_ref_check(&m->ref[j], j, err)) != FJ_OK) return st;
        const fj_drive_def *def = fj_drive_def_of(m->drive[j].kind);
        if (!def) {
            char f[32];
            snprintf(f, sizeof f, "ctrl[%d].kind", j);
            fj_err_set(err, f, NULL, m->drive[j].kind);
            return FJ_EKIND;
        }
        /* the inverter, for the command its drive gives; then the drive validates its parameters and derives its
         * coefficients and bands, knowing its inverter */
        if ((st = fj_inverter_init(&m->plant.inverter[j], j, def->output, m->T_s, &m->inv_c[j], err)) != FJ_OK)
            return st;
        m->split |= m->inv_c[j].kind == FJ_INV_PWM;
        fj_drive_env env;
        fj_drive_env_of(m, j, &env);
        if ((st = def->init(&m->drive[j].p, &m->drive_c[j], &env, &m->band_d[j], &m->band_q[j], err)) != FJ_OK)
            return st;
        if (def == &fj_drive_ideal) fj_plant_set_ideal(&m->plant, j);
    }
    /* the task layer's outer loop (fj_task.h), on the initialised arm; its output is every joint's external
     * reference (fj_step.c: run_outer) */
    if ((st = fj_outer_check(&m->outer, &m->plant.arm, n, err)) != FJ_OK) return st;
    if (m->outer.kind != FJ_OUTER_NONE)
        for (int j = 0; j < n; ++j) m->ref[j].kind = FJ_REF_EXTERNAL;
    /* what the entry points check again (model_sane) */
    fj_model_seen *s = &m->seen;
    memset(s, 0, sizeof *s);
    s->n = n;
    s->arm_kind = m->plant.arm.kind;
    for (int j = 0; j < n; ++j) {
        s->drive_kind[j] = m->drive[j].kind;
        s->inverter_kind[j] = m->plant.inverter[j].kind;
        s->ref_kind[j] = m->ref[j].kind;
        s->ref_table[j] = m->ref[j].table;
        s->ref_n_table[j] = m->ref[j].n_table;
        s->thermal_kind[j] = m->plant.thermal[j].kind;
    }
    s->outer_kind = m->outer.kind;
    s->outer_every = m->outer.every;
    s->outer_motion = m->outer.motion;
    s->outer_n_motion = m->outer.n_motion;
    m->magic = FJ_MAGIC;
    return FJ_OK;
}

/* The fields of an initialised model that size the loops and index the tables, checked again by every entry point:
 * the model is the caller's struct and may have been changed after fj_model_init. 0 if one is off (err names it). */
int fj_model_sane(const fj_model *m, fj_error *err) {
    const char *f = NULL;
    char buf[96];
    double v = 0.0;
    const fj_model_seen *s = &m->seen;
    if (m->n < 1 || m->n > FJ_MAX_JOINTS || m->n != m->plant.n || m->plant.arm.n != m->n || s->n != m->n) {
        snprintf(buf, sizeof buf, "n (changed after fj_model_init: must be plant.n = arm.n, 1 .. %d)", FJ_MAX_JOINTS);
        f = buf, v = m->n;
    } else if (m->nx != (FJ_NX_PER_JOINT + FJ_NE_PER_JOINT) * m->n) {
        f = "nx (changed after fj_model_init: must be 8 n)", v = m->nx;
    } else if (m->n_sub < 1 || m->n_sub > 1000) {
        f = "n_sub (must be 1 .. 1000)", v = m->n_sub;
    } else if (m->record_every < 1) {
        f = "record_every (must be >= 1)", v = (double)m->record_every;
    } else if (!(m->T_s > 0.0 && isfinite(m->T_s))) {
        f = "T_s (must be a finite number > 0)", v = m->T_s;
    } else if (m->plant.arm.kind != s->arm_kind) {
        f = "arm.kind (changed after fj_model_init: call it again)", v = m->plant.arm.kind;
    } else if (m->outer.kind != s->outer_kind || (m->outer.kind != FJ_OUTER_NONE &&
               (m->outer.every != s->outer_every || m->outer.motion != s->outer_motion ||
                m->outer.n_motion != s->outer_n_motion))) {
        f = "outer (kind, every or motion changed after fj_model_init: call it again)", v = m->outer.kind;
    }
    for (int j = 0; !f && j < m->n; ++j) {
        const fj_ref *r = &m->ref[j];
        if (m->drive[j].kind != s->drive_kind[j]) {
            snprintf(buf, sizeof buf, "ctrl[%d].kind (changed after fj_model_init: call it again)", j);
            f = buf, v = m->drive[j].kind;
        } else if (m->plant.thermal[j].kind != s->thermal_kind[j]) {
            snprintf(buf, sizeof buf, "joint[%d].thermal.kind (changed after fj_model_init: call it again)", j);
            f = buf, v = m->plant.thermal[j].kind;
        } else if (m->plant.inverter[j].kind != s->inverter_kind[j]) {
            snprintf(buf, sizeof buf, "inverter[%d].kind (changed after fj_model_init: call it again)", j);
            f = buf, v = m->plant.inverter[j].kind;
        } else if (r->kind != FJ_REF_EXTERNAL &&
                   (r->kind != s->ref_kind[j] || (r->kind == FJ_REF_TABLE && (r->table != s->ref_table[j] ||
                                                                               r->n_table != s->ref_n_table[j])))) {
            /* a reference may become FJ_REF_EXTERNAL between calls, and back to the one fj_model_init checked */
            snprintf(buf, sizeof buf, "ref[%d] (kind or table changed after fj_model_init: call it again)", j);
            f = buf, v = r->kind;
        }
    }
    for (int j = 0; !f && j < m->n; ++j)
        if (fj_sensing_check(&m->sensing[j], j, m->T_s, err) != FJ_OK) return 0; /* err names the field */
    if (!f) return 1;
    fj_err_set(err, f, NULL, v);
    return 0;
}

int fj_data_sane(const fj_data *d, fj_error *err) {
    const char *f = NULL;
    double v = 0.0;
    if (d->rec_capacity < 0 || (d->rec_capacity > 0 && !d->rec))
        f = "rec_capacity (must be >= 0, with rec a buffer of that many rows when > 0)", v = (double)d->rec_capacity;
    else if (d->rec_count < 0 || d->rec_count > d->rec_capacity)
        f = "rec_count (must be 0 .. rec_capacity)", v = (double)d->rec_count;
    else if (d->k < 0)
        f = "k (must be >= 0: samples done)", v = (double)d->k;
    if (!f) return 1;
    fj_err_set(err, f, NULL, v);
    return 0;
}
