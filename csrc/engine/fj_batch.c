/* The batched lanes' entry points (fj_batch.h, docs/batch.md): which models a lane takes and which may share a
 * batch, the lanes' parameters widened into the batch, and the choice of the lane kernel by the CPU's instruction
 * sets (the kernels are csrc/engine/lanes/fj_batch_lanes.c, compiled once per set). */
#include "fj_batch_impl.h"
#include "fj_plant_impl.h"
#include <stddef.h>
#include <stdio.h>
#include <string.h>

/* the lanes per vector of each instruction set the build compiled a kernel for (CMakeLists.txt defines them; the
 * portable one is always there) */
#ifndef FJ_LANES_PORTABLE
#define FJ_LANES_PORTABLE 2
#endif

int fj_batch_width(int isa) {
    switch (isa) {
    case FJ_ISA_PORTABLE: return FJ_LANES_PORTABLE;
#ifdef FJ_LANES_AVX2
    case FJ_ISA_AVX2: return FJ_LANES_AVX2;
#endif
#ifdef FJ_LANES_AVX512
    case FJ_ISA_AVX512: return FJ_LANES_AVX512;
#endif
    default: return 0;
    }
}

static int isa_available(int isa) {
#if defined(FJ_LANES_AVX2) || defined(FJ_LANES_AVX512)
    __builtin_cpu_init();
#endif
    switch (isa) {
    case FJ_ISA_PORTABLE: return 1;
#ifdef FJ_LANES_AVX2
    case FJ_ISA_AVX2: return __builtin_cpu_supports("avx2");
#endif
#ifdef FJ_LANES_AVX512
    case FJ_ISA_AVX512:
        return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
               __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl");
#endif
    default: return 0;
    }
}

int fj_batch_isa_best(void) {
    if (isa_available(FJ_ISA_AVX512)) return FJ_ISA_AVX512;
    if (isa_available(FJ_ISA_AVX2)) return FJ_ISA_AVX2;
    return FJ_ISA_PORTABLE;
}

/* ------------------------------------------------------------------ which models, and which together */
int fj_batch_supports(const fj_model *m, fj_error *why) {
    fj_error tmp;
    if (!why) why = &tmp;
    memset(why, 0, sizeof *why);
    if (!m || m->magic != FJ_MAGIC) {
        fj_err_set(why, "model (not initialised by fj_model_init)", NULL, 0.0);
        return 0;
    }
    for (int j = 0; j < m->n; ++j)
        if (m->inv_c[j].kind == FJ_INV_PWM) {
            char f[96];
            snprintf(f, sizeof f, "inverter[%d].kind = pwm (exact instants split each lane's sample apart)", j);
            fj_err_set(why, f, NULL, m->inv_c[j].kind);
            return 0;
        }
    /* A stage or kind that the lane kernel does not follow is refused here (docs/batch.md §5). */
    if (m->plant.arm.kind == FJ_ARM_EXTERNAL) {
        fj_err_set(why, "plant.arm.kind = external (the links of another model, held over each call)", NULL,
                   m->plant.arm.kind);
        return 0;
    }
    if (m->plant.c.ideal_any) {
        fj_err_set(why, "drive kind ideal (an ideal joint-torque source)", NULL, 0.0);
        return 0;
    }
    /* the outer loop (its updates lane by lane at the update instants) and the over-current protection (lane masks)
     * run in lanes */
    return 1;
}

int fj_batch_key(const fj_model *m, int64_t *key, int n_key) {
    int64_t k[FJ_BATCH_KEY_MAX];
    int c = 0;
    const fj_arm *a = &m->plant.arm;
    const int n = m->n;
    const int outer = m->outer.kind != FJ_OUTER_NONE;
    k[c++] = 2; /* the key's layout */
    k[c++] = n;
    k[c++] = a->kind;
    /* the planar fast path (fj_step runs an outer loop's pieces on the n-joint path) */
    k[c++] = a->kind == FJ_ARM_PLANAR2 && m->path == FJ_PATH_AUTO && !m->plant.c.damped && !outer;
    k[c++] = m->plant.c.cs;
    k[c++] = m->n_sub;
    /* the outer loop's kind and its update period in samples (the lanes update in step) */
    k[c++] = m->outer.kind;
    k[c++] = outer ? m->outer.every : 0;
    if (a->kind == FJ_ARM_SERIAL) {
        k[c++] = a->algo;
        k[c++] = a->allz_;
        for (int i = 0; i < n; ++i) {
            k[c++] = a->zaxis_[i];
            k[c++] = a->fastR_[i];
            k[c++] = a->rcode_[i];
            for (int r = 0; r < 3; ++r) k[c++] = a->fastR_[i] ? a->perm_[i][r] : 0;
            for (int r = 0; r < 3; ++r) k[c++] = a->fastR_[i] ? (int64_t)a->sg_[i][r] : 0;
        }
    }
    for (int j = 0; j < n; ++j) {
        k[c++] = m->drive[j].kind;
        k[c++] = m->inv_c[j].kind;
        k[c++] = m->sensing[j].kind;
    }
    /* a thermal network adds a stage after each sample (lane by lane): such lanes go together */
    k[c++] = m->plant.c.thermal_any;
    if (c > n_key || !key) return -1;
    memcpy(key, k, sizeof(int64_t) * (size_t)c);
    return c;
}

/* ------------------------------------------------------------------ init: the lanes' parameters, widened */
static void lane_params(const fj_model *m, fj_batch_params *bp) {
    memset(bp, 0, sizeof *bp);
    bp->plant = m->plant;
    for (int j = 0; j < FJ_MAX_JOINTS; ++j) {
        bp->drive_p[j] = m->drive[j].p;
        bp->drive_c[j] = m->drive_c[j];
        bp->inv_c[j] = m->inv_c[j];
        bp->band_d[j] = m->band_d[j];
        bp->band_q[j] = m->band_q[j];
        bp->loss_on[j] = j < m->n && m->inv_c[j].loss_on ? -1 : 0;
    }
    bp->T_s = m->T_s;
    bp->t_steady = m->t_steady;
    bp->record_every = m->record_every;
}

static fj_status lane_err(fj_error *err, int l, const char *what, fj_status st) {
    char f[160];
    snprintf(f, sizeof f, "lane[%d].%.120s", l, what);
    fj_err_set(err, f, NULL, err->value);
    return st;
}

/* lane l's model and data can step: initialised, reset, sane (err names lane and field otherwise) */
static fj_status lane_ready(const fj_model *m, const fj_data *d, int l, fj_error *err) {
    if (!m || !d) return lane_err(err, l, "model or data (NULL)", FJ_EARG);
    if (m->magic != FJ_MAGIC) return lane_err(err, l, "model (not initialised by fj_model_init)", FJ_EINIT);
    if (d->magic != FJ_MAGIC) return lane_err(err, l, "data (not reset by fj_data_reset)", FJ_EINIT);
    fj_error e;
    memset(&e, 0, sizeof e);
    if (!fj_model_sane(m, &e)) {
        err->value = e.value;
        return lane_err(err, l, e.field, FJ_EARG);
    }
    return FJ_OK;
}

fj_status fj_batch_init(fj_batch *b, fj_model *const *m, fj_data *const *d, int n_lanes, int isa, fj_error *err) {
    fj_error tmp;
    if (!err) err = &tmp;
    memset(err, 0, sizeof *err);
    if (!b || !m || !d) return FJ_EARG;
    b->magic = 0;
    if (n_lanes < 1 || n_lanes > FJ_BATCH_MAX)
        return fj_err_set(err, "n_lanes", "1 .. FJ_BATCH_MAX = 16", n_lanes);
    if (isa == FJ_ISA_AUTO) isa = fj_batch_isa_best();
    if (!fj_batch_width(isa) || !isa_available(isa))
        return fj_err_set(err, "isa (not built in, or this CPU lacks it)", "1 portable, 2 avx2, 3 avx512", isa);
    int64_t key0[FJ_BATCH_KEY_MAX], key[FJ_BATCH_KEY_MAX];
    int nk0 = 0;
    for (int l = 0; l < n_lanes; ++l) {
        fj_status st = lane_ready(m[l], d[l], l, err);
        if (st != FJ_OK) return st;
        fj_error why;
        if (!fj_batch_supports(m[l], &why)) {
            err->value = why.value;
            return lane_err(err, l, why.field, FJ_EARG);
        }
        const int nk = fj_batch_key(m[l], l ? key : key0, FJ_BATCH_KEY_MAX);
        if (l == 0) {
            nk0 = nk;
        } else if (nk != nk0 || memcmp(key, key0, sizeof(int64_t) * (size_t)nk) != 0) {
            int i = 0;
            while (i < nk && i < nk0 && key[i] == key0[i]) ++i;
            err->value = i;
            return lane_err(err, l, "structure (differs from lane 0's: fj_batch_key, entry in value)", FJ_EARG);
        }
    }
    const int W = fj_batch_width(isa);
    b->isa = isa;
    b->width = W;
    b->n_lanes = n_lanes;
    memset(&b->err, 0, sizeof b->err);
    for (int l = 0; l < FJ_BATCH_MAX; ++l) {
        b->m[l] = l < n_lanes ? m[l] : NULL;
        b->d[l] = l < n_lanes ? d[l] : NULL;
        b->status[l] = FJ_OK;
    }
    /* group g's lane image: word w of lane l's fj_batch_params at element l of vector w (padding: the group's first
     * lane's parameters) */
    enum { NW = sizeof(fj_batch_params) / sizeof(double) };
    const int groups = (n_lanes + W - 1) / W;
    for (int g = 0; g < groups; ++g) {
        double *img = fj_batch_group_params(b, g);
        for (int l = 0; l < W; ++l) {
            const int L = g * W + l < n_lanes ? g * W + l : g * W;
            fj_batch_params bp;
            lane_params(m[L], &bp);
            const double *src = (const double *)(const void *)&bp;
            for (size_t w = 0; w < NW; ++w) memcpy(&img[w * (size_t)W + (size_t)l], &src[w], sizeof(double));
        }
    }
    b->magic = FJ_MAGIC;
    return FJ_OK;
}

/* ------------------------------------------------------------------ stepping, resetting */
static fj_status run_kernel(fj_batch *b, int64_t n_samples) {
    switch (b->isa) {
#ifdef FJ_LANES_AVX512
    case FJ_ISA_AVX512: return fj_batch_run_avx512(b, n_samples);
#endif
#ifdef FJ_LANES_AVX2
    case FJ_ISA_AVX2: return fj_batch_run_avx2(b, n_samples);
#endif
    default: return fj_batch_run_portable(b, n_samples);
    }
}

void fj_batch_lane_thermal(fj_batch *b, int l) {
    const fj_model *m = b->m[l];
    const fj_data *d = b->d[l];
    const size_t W = (size_t)b->width;
    double *img = fj_batch_group_params(b, l / b->width);
    const size_t e = (size_t)(l % b->width);
    fj_plant_coeffs c; /* only joint j's four fields are written and read */
    for (int j = 0; j < m->n; ++j) {
        if (m->plant.thermal[j].kind == FJ_THERMAL_NONE) continue;
        c.ideal[j] = 0; /* the lanes take no ideal drive (fj_batch_supports) */
        fj_plant_coeffs_thermal(&m->plant, j, d->th[j].R, d->th[j].kappa, &c);
        const size_t base = offsetof(fj_batch_params, plant) + offsetof(fj_plant, c);
        const size_t jo = (size_t)j * sizeof(double);
        img[(base + offsetof(fj_plant_coeffs, R15) + jo) / 8 * W + e] = c.R15[j];
        img[(base + offsetof(fj_plant_coeffs, RL) + jo) / 8 * W + e] = c.RL[j];
        img[(base + offsetof(fj_plant_coeffs, gkt) + jo) / 8 * W + e] = c.gkt[j];
        img[(base + offsetof(fj_plant_coeffs, lamL) + jo) / 8 * W + e] = c.lamL[j];
    }
}

fj_status fj_batch_step(fj_batch *b, int64_t n_samples) {
    if (!b) return FJ_EARG;
    if (b->magic != FJ_MAGIC) return FJ_EINIT;
    memset(&b->err, 0, sizeof b->err);
    if (n_samples < 0) return fj_err_set(&b->err, "n_samples", ">= 0", (double)n_samples);
    for (int l = 0; l < b->n_lanes; ++l) {
        const fj_status st = lane_ready(b->m[l], b->d[l], l, &b->err);
        if (st != FJ_OK) return st;
    }
    /* a thermal network (lane 0's structure is every lane's, fj_batch_key): each lane's coefficients at the
     * temperatures its data holds now (a reset lane's too); the kernel keeps them after each sample */
    if (b->m[0]->plant.c.thermal_any)
        for (int l = 0; l < b->n_lanes; ++l)
            if (b->status[l] == FJ_OK) fj_batch_lane_thermal(b, l);
    return run_kernel(b, n_samples);
}

fj_status fj_batch_reset(fj_batch *b, uint32_t mask, const double *x0, int nx0) {
    if (!b) return FJ_EARG;
    if (b->magic != FJ_MAGIC) return FJ_EINIT;
    memset(&b->err, 0, sizeof b->err);
    for (int l = 0; l < b->n_lanes; ++l) {
        if (!((mask >> l) & 1u)) continue;
        if (x0) {
            const fj_status st = fj_data_reset(b->m[l], b->d[l], x0 + (size_t)l * (size_t)(nx0 > 0 ? nx0 : 0), nx0);
            if (st != FJ_OK) {
                b->err = b->d[l]->err;
                return lane_err(&b->err, l, b->d[l]->err.field, st);
            }
        } else if (b->d[l]->magic != FJ_MAGIC) {
            return lane_err(&b->err, l, "data (not reset by fj_data_reset)", FJ_EINIT);
        }
        b->status[l] = FJ_OK;
    }
    return FJ_OK;
}

/* ------------------------------------------------------------------ the fields the lanes know */
const char *fj_batch_known_fields(int which) {
    static const char *const known[] = {
        /* fj_model */
        "plant,drive,ref,sensing,T_s,n_sub,record_every,t_steady,path,n,nx,magic,split,band_d,band_q,drive_c,inv_c,"
        "th_c,seen,outer",
        /* fj_data */
        "x,k,t,sens,ref_ext,outer,out,cmd,drive,inv,u_d,u_q,acc,th,rec,rec_capacity,rec_count,fail_t,fail_k,fail_x,"
        "fail_x_prev,fail_src,err,magic",
        /* fj_plant */
        "n,arm,joint,inverter,thermal,k_t,u_max,c",
        /* fj_joint */
        "k,d,J,gamma,k_omega,R,L,lambda0,P,theta_e0",
        /* fj_inverter */
        "kind,U0,f_pwm,updates,dead_time,loss,i_peak,protection",
        /* fj_arm */
        "kind,n,M1,M2,L1,L2,g,R0,p0,axis,mass,com,inertia,gravity,algo,ready,mc_,Io_,zaxis_,allz_,fastR_,perm_,sg_,"
        "k_v,k_c,eps_c,rcode_,qdd_ext",
        /* fj_sensing */
        "kind,seed,torque,tau_std,tau_bias,tau_res,link_bits,motor_bits,current,i_std,i_offset,i_gain,i_range,"
        "i_bits,angle,delay,deriv,diff",
        /* fj_accum */
        "peak_abs_iq,peak_abs_emf,n_emf_over,n_transitions,n_out_band,n_updates,n_dq_clipped,sum_e2,sum_e2_steady,"
        "max_abs_e_steady,n_steady,e_inv,e_inv_sw",
    };
    return which >= 0 && which < (int)(sizeof known / sizeof known[0]) ? known[which] : NULL;
}
