/* The seed paper's robot (docs/model.md §6, friction defaults of §2) as a filled fj_model, for the C-only
 * tools (tests/c/test_core.c, bench/fj_bench.c); Python builds the same plant from its presets. The caller sets
 * the references. ctrl selects the drive by its table name ("pd", "dsmc", "sme") with the paper's gains. */
#ifndef FJ_PAPER_MODEL_H
#define FJ_PAPER_MODEL_H
#include "fj.h"
#include "fjc_pd.h"
#include "fjc_dsmc.h"
#include "fjc_sme.h"
#include <string.h>

/* The SME's nominal design model (a_hat, b_hat) of joint j of the paper's planar arm, from the nominal stiffness
 * k_n (paper eq. 39-40 with erratum E7 of docs/errata.md). It is the paper's tuning rule, so it is not part of the
 * controller library: Python has it in src/flexjoint/config/presets.py (sme_nominal_planar2). This copy for the
 * C-only tools does the same operations in the same order, so both give the same bits:
 *   gamma^2 J_m,n = 1.3 J,  J_l1,n = 1.5 (L1^2 M1 + (L1+L2)^2 M2),  J_l2,n = 1.5 L2^2 M2
 *   a_hat = k_n / (gamma^2 J_m,n) + k_n / J_l,n,   b_hat = k_n gamma / (gamma^2 J_m,n) */
static void fj_paper_sme_nominal(double k_n, double J, double gamma, const fj_arm *arm, int j, double *a_hat,
                                 double *b_hat) {
    const double jm = 1.3 * J;
    const double L1 = arm->L1, L2 = arm->L2, M1 = arm->M1, M2 = arm->M2;
    const double jl = (j == 0) ? 1.5 * (L1 * L1 * M1 + (L1 + L2) * (L1 + L2) * M2) : 1.5 * L2 * L2 * M2;
    *a_hat = k_n / jm + k_n / jl;
    *b_hat = k_n * gamma / jm;
}

static void fj_paper_model(fj_model *m, const char *ctrl) {
    memset(m, 0, sizeof *m);
    fj_arm *arm = &m->plant.arm;
    m->plant.n = 2;
    arm->kind = FJ_ARM_PLANAR2;
    arm->n = 2;
    arm->M1 = 4.0;
    arm->M2 = 2.0;
    arm->L1 = 0.5;
    arm->L2 = 0.5;
    arm->g = 9.81;
    arm->eps_c = 0.01;
    m->T_s = 1e-6;
    m->n_sub = 1;
    m->record_every = 100;
    m->t_steady = 0.1;
    for (int j = 0; j < 2; ++j) {
        arm->k_v[j] = 1.0;
        arm->k_c[j] = 0.5;
        fj_joint *jp = &m->plant.joint[j];
        jp->k = 10000.0;
        jp->J = 1.5;
        jp->gamma = 40.0;
        jp->k_omega = 1.0;
        jp->R = 0.68;
        jp->L = 44.5e-3;
        jp->lambda0 = 0.24;
        jp->P = 4.0;
        jp->theta_e0 = 0.0;
        m->plant.inverter[j].U0 = 120.0;
        fj_drive *c = &m->drive[j];
        c->kind = fj_drive_find(ctrl);
        /* the slot's parameters are the struct of its kind (fj_drive_params_type) */
        if (strcmp(ctrl, "pd") == 0) {
            fjc_pd_params *q = (fjc_pd_params *)&c->p;
            q->k_p = 4.0;
            q->k_d = 0.05;
            q->i_max = 60.0;
        } else if (strcmp(ctrl, "dsmc") == 0) {
            fjc_dsmc_params *q = (fjc_dsmc_params *)&c->p;
            q->c0 = 20000.0;
            q->c1 = 200.0;
            q->kappa = 3.84e5;
        } else if (strcmp(ctrl, "sme") == 0) {
            fjc_sme_params *q = (fjc_sme_params *)&c->p;
            q->c0 = 20000.0;
            q->c1 = 200.0;
            q->M_s = 2e6;
            q->mu = 1e-3;
            q->i_max = 60.0;
            q->k_t = 1.5 * jp->P * jp->lambda0;
            fj_paper_sme_nominal(5000.0, jp->J, jp->gamma, arm, j, &q->a_hat, &q->b_hat);
        }
    }
}
#endif
