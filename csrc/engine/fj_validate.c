/* fj_model_init: validate the whole model and derive what the run needs, layer by layer (plant, then per joint
 * sensing, reference and drive). Every rejection names the field, its value and the allowed range in d->err. */
#include "fj_engine_impl.h"
#include <stdio.h>
#include <string.h>

fj_status fj_bad_param(fj_error *err, const char *prefix, const fj_param_ref *ps, int np) {
    char f[64];
    for (int k = 0; k < np; ++k) {
        const int ok = isfinite(ps[k].v) && (ps[k].min_zero ? ps[k].v >= 0.0 : ps[k].v > 0.0);
        if (!ok) {
            snprintf(f, sizeof f, "%s.%s", prefix, ps[k].name);
            return fj_err_set(err, f, ps[k].min_zero ? "a finite number >= 0" : "a finite number > 0", ps[k].v);
        }
    }
    return fj_err_set(err, prefix, NULL, 0.0);
}

fj_status fj_model_init(fj_model *m, fj_data *d) {
    if (!m || !d) return FJ_EARG;
    fj_error *err = &d->err;
    memset(err, 0, sizeof *err);
    m->magic = 0;
    d->magic = 0;
    /* plant: arm and joints (the arm's joint count follows the plant's) */
    if (m->plant.n < 1 || m->plant.n > FJ_MAX_JOINTS)
        return fj_err_set(err, "n (must be 1 .. FJ_MAX_JOINTS = 8)", NULL, m->plant.n);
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
    for (int j = 0; j < n; ++j) {
        if ((st = fj_sensing_check(&m->sensing[j], j, m->T_s, err)) != FJ_OK) return st;
        if ((st = fj_ref_check(&m->ref[j], j, err)) != FJ_OK) return st;
        /* drive: the table entry of its kind validates its parameters and derives coefficients and bands */
        const fj_drive_def *def = fj_drive_def_of(m->drive[j].kind);
        if (!def) {
            char f[32];
            snprintf(f, sizeof f, "ctrl[%d].kind", j);
            fj_err_set(err, f, NULL, m->drive[j].kind);
            return FJ_EKIND;
        }
        if ((st = def->init(m, j, err)) != FJ_OK) return st;
        /* inverter loss model (fj_inverter.h) */
        const fj_inverter_loss *l = &m->inverter[j];
        char f[16];
        const fj_param_ref ls[] = {{"V0", l->V0, 1}, {"r_on", l->r_on, 1}, {"E_sw", l->E_sw, 1}};
        snprintf(f, sizeof f, "inverter[%d]", j);
        for (int i = 0; i < 3; ++i)
            if (!(isfinite(ls[i].v) && ls[i].v >= 0.0)) return fj_bad_param(err, f, ls, 3);
        if (l->E_sw > 0.0) {
            const fj_param_ref rs[] = {{"U_ref", l->U_ref, 0}, {"I_ref", l->I_ref, 0}};
            for (int i = 0; i < 2; ++i)
                if (!(isfinite(rs[i].v) && rs[i].v > 0.0)) return fj_bad_param(err, f, rs, 2);
        }
    }
    m->magic = FJ_MAGIC;
    return FJ_OK;
}
