/* The FMU wrapper's version-independent part (fj_fmu.h; docs/fmi.md): resources, the state machine, variables,
 * stepping. Every entry point checks its arguments and the call order and answers with a status and a logged
 * message, never by crashing; the model and data are changed only by calls that succeed.
 *
 * A communication step [t_c, t_c + h) is h / T_s whole samples of fj_step. Outputs at t_c (docs/fmi.md "Outputs"):
 *   FJF_OUT_NOW   the record row of the sample that starts at t_c: the state at t_c and what follows from it alone
 *                 (tau, tau_dot, tau_ddot, currents, angles). It is computed when first asked for, by one sample of
 *                 fj_step on a copy of the data (the run itself is not advanced), so it is the row fj.simulate
 *                 records at t_c, bit for bit;
 *   FJF_OUT_LAST  the record row of the last sample [t_c - T_s, t_c) (voltages, losses, switch states of that sample),
 *                 recorded by the step's last fj_step call;
 *   FJF_OUT_DATA  a double of fj_data at t_c (energies, accumulators). */
#include "fj_fmu.h"
#include "fj.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FJF_MAX_FILE_BYTES ((int64_t)1 << 30)
#define FJF_MAX_VR (1u << 20)

typedef enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED, MODE_FAILED } fjf_mode;

static const char *const MODE_NAMES[] = {"Instantiated", "Initialization Mode", "Step Mode", "Terminated",
                                         "Failed (a step failed: only get, reset, terminate and free remain)"};

typedef struct {
    uint32_t vr;
    uint32_t kind;
    uint64_t where;
    double start;
    uint64_t also;
    char name[FJF_NAME_BYTES];
} fjf_var;

struct fjf_inst {
    char name[128];
    fjf_logger log;
    int logging_on;
    int mode;
    double t_start;
    int n;
    double T_s;
    /* the model as loaded (pointers relocated), the model in use, a copy for validating parameter changes */
    fj_model m0, m, m_try;
    /* the run's data, a copy for the output row at t_c, scratch for fj_model_init's report */
    fj_data d, d_peek, d_scratch;
    double row_now[FJ_NREC * FJ_MAX_JOINTS];
    double row_last[FJ_NREC * FJ_MAX_JOINTS];
    int now_valid, have_last;
    double x0[FJ_NX_PER_JOINT * FJ_MAX_JOINTS];
    double *tables;        /* the arrays the model points into */
    fjf_var *vars;
    size_t n_vars;
    double *values;        /* current value of each variable (inputs and parameters) */
    int32_t *index;        /* value reference -> variable index, -1 where none */
    uint32_t max_vr;
};

/* ------------------------------------------------------------------ logging */
static void emit(const fjf_logger *lg, const char *name, int status, const char *category, const char *msg) {
    if (lg && lg->fn && lg->cb) lg->fn(lg, name, status, category, msg);
}

static void vlog(fjf_inst *f, const fjf_logger *lg, const char *name, int status, const char *caller,
                 const char *fmt, va_list ap) {
    char msg[1024];
    int k = snprintf(msg, sizeof msg, "%s: ", caller ? caller : "flexjoint FMU");
    if (k < 0) k = 0;
    if ((size_t)k < sizeof msg) vsnprintf(msg + k, sizeof msg - (size_t)k, fmt, ap);
    const char *cat = status >= FJF_ERROR ? "logStatusError" : status == FJF_WARNING ? "logStatusWarning" : "logEvents";
    (void)f;
    emit(lg, name, status, cat, msg);
}

fjf_status fjf_error(fjf_inst *f, const char *caller, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    if (f) vlog(f, &f->log, f->name, FJF_ERROR, caller, fmt, ap);
    va_end(ap);
    return FJF_ERROR;
}

void fjf_debug(fjf_inst *f, const char *caller, const char *fmt, ...) {
    if (!f || !f->logging_on) return;
    va_list ap;
    va_start(ap, fmt);
    vlog(f, &f->log, f->name, FJF_OK, caller, fmt, ap);
    va_end(ap);
}

/* an error before an instance exists */
static void early_error(const fjf_logger *lg, const char *name, const char *caller, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static void early_error(const fjf_logger *lg, const char *name, const char *caller, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(NULL, lg, name, FJF_ERROR, caller, fmt, ap);
    va_end(ap);
}

void fjf_set_logging(fjf_inst *f, int on) {
    if (f) f->logging_on = on;
}

/* ------------------------------------------------------------------ the resources file */
static uint32_t rd_u32(const unsigned char *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint64_t rd_u64(const unsigned char *p) { return (uint64_t)rd_u32(p) | (uint64_t)rd_u32(p + 4) << 32; }
static double rd_f64(const unsigned char *p) {
    const uint64_t u = rd_u64(p);
    double v;
    memcpy(&v, &u, sizeof v);
    return v;
}

static uint64_t fnv1a(const unsigned char *p, size_t n) {
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n; ++i) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}

/* a NUL-terminated string of at most cap bytes */
static int str_ok(const unsigned char *p, size_t cap) { return memchr(p, 0, cap) != NULL; }

/* [off, off + len) inside a file of size bytes */
static int in_file(uint64_t off, uint64_t len, uint64_t size) { return off <= size && len <= size - off; }

typedef struct {
    unsigned char *buf;
    uint64_t size;
} blob;

/* resource_dir + "flexjoint.bin" into a freshly allocated buffer; 0 and a message on failure */
static int read_file(const char *dir, blob *b, char *msg, size_t cap) {
    size_t ld = strlen(dir);
    const int sep = ld > 0 && (dir[ld - 1] == '/' || dir[ld - 1] == '\\');
    const size_t lp = ld + 1 + sizeof FJF_RESOURCE_FILE;
    char *path = malloc(lp);
    if (!path) return snprintf(msg, cap, "out of memory"), 0;
    snprintf(path, lp, "%s%s%s", dir, sep ? "" : "/", FJF_RESOURCE_FILE);
    FILE *fp = fopen(path, "rb");
    if (!fp) {
        snprintf(msg, cap, "cannot open the resources file %s: %s (the FMU's resources folder is incomplete)", path,
                 strerror(errno));
        free(path);
        return 0;
    }
    long size = -1;
    if (fseek(fp, 0, SEEK_END) == 0) size = ftell(fp);
    if (size < 0 || fseek(fp, 0, SEEK_SET) != 0) {
        snprintf(msg, cap, "cannot read the resources file %s: %s", path, strerror(errno));
        fclose(fp), free(path);
        return 0;
    }
    if ((int64_t)size > FJF_MAX_FILE_BYTES) {
        snprintf(msg, cap, "the resources file %s has %ld bytes; allowed at most %lld", path, size,
                 (long long)FJF_MAX_FILE_BYTES);
        fclose(fp), free(path);
        return 0;
    }
    b->buf = malloc(size > 0 ? (size_t)size : 1);
    b->size = (uint64_t)size;
    if (!b->buf || fread(b->buf, 1, (size_t)size, fp) != (size_t)size) {
        snprintf(msg, cap, "cannot read the resources file %s (%ld bytes)", path, size);
        free(b->buf), b->buf = NULL;
        fclose(fp), free(path);
        return 0;
    }
    fclose(fp);
    free(path);
    return 1;
}

/* Checks the file against this binary and fills the instance (model relocated, variables, x0). 0 + message. */
static int load(fjf_inst *f, const blob *b, const char *token, char *msg, size_t cap) {
    const unsigned char *p = b->buf;
    const uint64_t size = b->size;
    if (size < FJF_HEADER_BYTES)
        return snprintf(msg, cap, "the resources file has %llu bytes, less than its header (%d): truncated or not a "
                        "flexjoint FMU's resources; re-export the FMU", (unsigned long long)size, FJF_HEADER_BYTES), 0;
    if (memcmp(p, "FJFMURES", 8) != 0)
        return snprintf(msg, cap, "the resources file is not a flexjoint FMU's (no FJFMURES magic); re-export the "
                        "FMU"), 0;
    if (rd_u32(p + 8) != FJF_FORMAT || rd_u32(p + 12) != FJF_HEADER_BYTES)
        return snprintf(msg, cap, "the resources file has format %u (header %u bytes); this binary reads format %d "
                        "(%d bytes): the binary and the resources are from different exports",
                        rd_u32(p + 8), rd_u32(p + 12), FJF_FORMAT, FJF_HEADER_BYTES), 0;
    if (rd_u64(p + 16) != size)
        return snprintf(msg, cap, "the resources file has %llu bytes but its header says %llu: truncated or "
                        "corrupt; re-export the FMU", (unsigned long long)size,
                        (unsigned long long)rd_u64(p + 16)), 0;
    if (fnv1a(p + 32, (size_t)(size - 32)) != rd_u64(p + 24))
        return snprintf(msg, cap, "the resources file's checksum does not match its contents: it was changed or "
                        "corrupted after export; re-export the FMU"), 0;
    char version[33];
    memcpy(version, p + 32, 32);
    version[32] = 0;
    if (strcmp(version, fj_version()) != 0)
        return snprintf(msg, cap, "the resources were exported by flexjoint %s, this binary is flexjoint %s: they "
                        "do not belong together; re-export the FMU", version, fj_version()), 0;
    if (!str_ok(p + 64, 64)) return snprintf(msg, cap, "the resources file's token is not a string"), 0;
    if (token && strcmp((const char *)(p + 64), token) != 0)
        return snprintf(msg, cap, "instantiation token '%s' is not the resources' '%s': modelDescription.xml and "
                        "resources/ come from different exports", token, (const char *)(p + 64)), 0;
    const uint64_t s_model = rd_u64(p + 128), s_data = rd_u64(p + 136);
    if (s_model != sizeof(fj_model) || s_data != sizeof(fj_data) || rd_u32(p + 144) != FJ_NREC)
        return snprintf(msg, cap, "the resources were written for sizeof(fj_model) = %llu, sizeof(fj_data) = %llu, "
                        "FJ_NREC = %u; this binary has %zu, %zu, %d: re-export the FMU",
                        (unsigned long long)s_model, (unsigned long long)s_data, rd_u32(p + 144), sizeof(fj_model),
                        sizeof(fj_data), FJ_NREC), 0;
    const uint32_t n = rd_u32(p + 148);
    const double T_s = rd_f64(p + 152);
    if (n < 1 || n > FJ_MAX_JOINTS) return snprintf(msg, cap, "resources: n = %u joints; allowed 1 .. %d", n,
                                                    FJ_MAX_JOINTS), 0;
    if (!(T_s > 0.0 && isfinite(T_s))) return snprintf(msg, cap, "resources: T_s = %g; allowed > 0", T_s), 0;
    const uint64_t o_model = rd_u64(p + 160), l_model = rd_u64(p + 168), o_tab = rd_u64(p + 176),
                   l_tab = rd_u64(p + 184), o_rel = rd_u64(p + 192), n_rel = rd_u64(p + 200),
                   o_var = rd_u64(p + 208), n_var = rd_u64(p + 216), o_x0 = rd_u64(p + 224), n_x0 = rd_u64(p + 232);
    if (l_model != sizeof(fj_model) || !in_file(o_model, l_model, size))
        return snprintf(msg, cap, "resources: the model section is out of the file or not sizeof(fj_model)"), 0;
    if (l_tab % 8 != 0 || !in_file(o_tab, l_tab, size))
        return snprintf(msg, cap, "resources: the tables section is out of the file"), 0;
    if (n_rel > size / 16 || !in_file(o_rel, n_rel * 16, size))
        return snprintf(msg, cap, "resources: the relocation section is out of the file"), 0;
    if (n_var < 1 || n_var > FJF_MAX_VR || !in_file(o_var, n_var * FJF_VAR_BYTES, size))
        return snprintf(msg, cap, "resources: the variable section is out of the file"), 0;
    if (n_x0 != (uint64_t)FJ_NX_PER_JOINT * n || !in_file(o_x0, n_x0 * 8, size))
        return snprintf(msg, cap, "resources: the initial state is not 6 n = %u values", FJ_NX_PER_JOINT * n), 0;
    f->n = (int)n;
    f->T_s = T_s;
    for (uint64_t i = 0; i < n_x0; ++i) f->x0[i] = rd_f64(p + o_x0 + 8 * i);
    /* the tables, 8-byte aligned, and the model with its pointers into them */
    f->tables = malloc(l_tab > 0 ? (size_t)l_tab : 8);
    if (!f->tables) return snprintf(msg, cap, "out of memory"), 0;
    memcpy(f->tables, p + o_tab, (size_t)l_tab);
    memcpy(&f->m0, p + o_model, sizeof(fj_model));
    for (uint64_t r = 0; r < n_rel; ++r) {
        const uint64_t at = rd_u64(p + o_rel + 16 * r), to = rd_u64(p + o_rel + 16 * r + 8);
        if (at % sizeof(void *) != 0 || at > sizeof(fj_model) - sizeof(void *) || to % 8 != 0 || to >= l_tab)
            return snprintf(msg, cap, "resources: relocation %llu (model offset %llu -> table offset %llu) is out "
                            "of range", (unsigned long long)r, (unsigned long long)at, (unsigned long long)to), 0;
        const double *target = f->tables + to / 8;
        memcpy((unsigned char *)&f->m0 + at, &target, sizeof target);
    }
    /* the variables */
    f->n_vars = (size_t)n_var;
    f->vars = calloc((size_t)n_var, sizeof *f->vars);
    f->values = calloc((size_t)n_var, sizeof *f->values);
    if (!f->vars || !f->values) return snprintf(msg, cap, "out of memory"), 0;
    uint32_t max_vr = 0;
    for (uint64_t i = 0; i < n_var; ++i) {
        const unsigned char *r = p + o_var + FJF_VAR_BYTES * i;
        fjf_var *v = &f->vars[i];
        v->vr = rd_u32(r);
        v->kind = rd_u32(r + 4);
        v->where = rd_u64(r + 8);
        v->start = rd_f64(r + 16);
        v->also = rd_u64(r + 24);
        if (!str_ok(r + 32, FJF_NAME_BYTES) || r[32] == 0)
            return snprintf(msg, cap, "resources: variable %llu has no name", (unsigned long long)i), 0;
        memcpy(v->name, r + 32, FJF_NAME_BYTES);
        uint64_t lim = 0;
        switch (v->kind) {
        case FJF_PARAM: case FJF_INPUT_MODEL: lim = sizeof(fj_model) - sizeof(double) + 1; break;
        case FJF_INPUT_DATA: case FJF_OUT_DATA: lim = sizeof(fj_data) - sizeof(double) + 1; break;
        case FJF_INPUT_STATE: lim = (uint64_t)FJ_NX_PER_JOINT * n; break;
        case FJF_OUT_NOW: case FJF_OUT_LAST: lim = (uint64_t)FJ_NREC * n; break;
        case FJF_TIME: lim = 1; break;
        default:
            return snprintf(msg, cap, "resources: variable %s has kind %u; this binary knows 1 .. 8", v->name,
                            v->kind), 0;
        }
        if (v->where >= lim || (v->kind == FJF_INPUT_STATE && v->also > lim))
            return snprintf(msg, cap, "resources: variable %s (kind %u) points at %llu, out of range", v->name,
                            v->kind, (unsigned long long)v->where), 0;
        if (v->vr >= FJF_MAX_VR)
            return snprintf(msg, cap, "resources: variable %s has value reference %u; allowed < %u", v->name, v->vr,
                            FJF_MAX_VR), 0;
        if (v->vr > max_vr) max_vr = v->vr;
    }
    f->max_vr = max_vr;
    f->index = malloc(sizeof *f->index * ((size_t)max_vr + 1));
    if (!f->index) return snprintf(msg, cap, "out of memory"), 0;
    for (uint32_t i = 0; i <= max_vr; ++i) f->index[i] = -1;
    for (size_t i = 0; i < f->n_vars; ++i) {
        if (f->index[f->vars[i].vr] >= 0)
            return snprintf(msg, cap, "resources: value reference %u is used twice (%s, %s)", f->vars[i].vr,
                            f->vars[f->index[f->vars[i].vr]].name, f->vars[i].name), 0;
        f->index[f->vars[i].vr] = (int32_t)i;
    }
    return 1;
}

/* ------------------------------------------------------------------ model and data */
static void core_message(const fj_error *e, fj_status st, char *msg, size_t cap) {
    char field[sizeof e->field + 1];
    memcpy(field, e->field, sizeof e->field);
    field[sizeof e->field] = 0;
    snprintf(msg, cap, "%s = %.17g (core status %d)", field[0] ? field : "(no field named)", e->value, (int)st);
}

static double *model_double(fj_model *m, uint64_t off) { return (double *)(void *)((unsigned char *)m + off); }
static double *data_double(fj_data *d, uint64_t off) { return (double *)(void *)((unsigned char *)d + off); }

static void write_double(void *at, double v) { memcpy(at, &v, sizeof v); }
static double read_double(const void *at) {
    double v;
    memcpy(&v, at, sizeof v);
    return v;
}

/* a value for a message: NaN and Inf spelled the same on every platform */
static const char *num(double v, char *buf, size_t cap) {
    if (isnan(v)) return "NaN";
    if (isinf(v)) return v > 0 ? "Inf" : "-Inf";
    snprintf(buf, cap, "%g", v);
    return buf;
}

/* No record buffer: fj_step checks that the data's record bookkeeping is consistent (0 <= rec_count <=
 * rec_capacity, a buffer when the capacity is > 0), so the three change together. */
static void no_records(fj_data *d) {
    d->rec = NULL;
    d->rec_capacity = 0;
    d->rec_count = 0;
}

/* fj_data_reset from x0 with the state inputs applied, then the data inputs written; 0 + message */
static int reset_data(fjf_inst *f, char *msg, size_t cap) {
    double x0[FJ_NX_PER_JOINT * FJ_MAX_JOINTS];
    const int nx0 = FJ_NX_PER_JOINT * f->n;
    memcpy(x0, f->x0, sizeof(double) * (size_t)nx0);
    for (size_t i = 0; i < f->n_vars; ++i) {
        const fjf_var *v = &f->vars[i];
        if (v->kind != FJF_INPUT_STATE) continue;
        x0[v->where] = f->values[i];
        if (v->also) x0[v->also - 1] = f->values[i];
    }
    no_records(&f->d);
    const fj_status st = fj_data_reset(&f->m, &f->d, x0, nx0);
    if (st != FJ_OK) {
        char core[160];
        core_message(&f->d.err, st, core, sizeof core);
        snprintf(msg, cap, "the core rejected the initial state: %s", core);
        return 0;
    }
    for (size_t i = 0; i < f->n_vars; ++i)
        if (f->vars[i].kind == FJF_INPUT_DATA) write_double(data_double(&f->d, f->vars[i].where), f->values[i]);
    f->now_valid = 0;
    f->have_last = 0;
    memset(f->row_last, 0, sizeof f->row_last);
    return 1;
}

/* the model from the loaded one and the variables at their start values; 0 + message */
static int restart(fjf_inst *f, char *msg, size_t cap) {
    memcpy(&f->m, &f->m0, sizeof f->m);
    for (size_t i = 0; i < f->n_vars; ++i) {
        const fjf_var *v = &f->vars[i];
        f->values[i] = v->start;
        if (v->kind == FJF_PARAM || v->kind == FJF_INPUT_MODEL) write_double(model_double(&f->m, v->where), v->start);
    }
    const fj_status st = fj_model_init(&f->m, &f->d_scratch);
    if (st != FJ_OK) {
        char core[160];
        core_message(&f->d_scratch.err, st, core, sizeof core);
        snprintf(msg, cap, "the core rejected the model in the resources: %s", core);
        return 0;
    }
    f->mode = MODE_INSTANTIATED;
    f->t_start = 0.0;
    return reset_data(f, msg, cap);
}

static void free_parts(fjf_inst *f) {
    free(f->tables);
    free(f->vars);
    free(f->values);
    free(f->index);
}

fjf_inst *fjf_instantiate(const char *caller, const char *name, const char *token, const char *resource_dir,
                          const fjf_logger *log, int logging_on) {
    const char *nm = name ? name : "";
    if (!name || !name[0]) {
        early_error(log, nm, caller, "instanceName is empty; give the instance a name");
        return NULL;
    }
    if (!token) {
        early_error(log, nm, caller, "instantiationToken is NULL; pass the modelDescription's token");
        return NULL;
    }
    if (!resource_dir || !resource_dir[0]) {
        early_error(log, nm, caller, "no resource location given; the FMU needs its resources folder");
        return NULL;
    }
    fjf_inst *f = calloc(1, sizeof *f);
    if (!f) {
        early_error(log, nm, caller, "out of memory (%zu bytes for the instance)", sizeof *f);
        return NULL;
    }
    snprintf(f->name, sizeof f->name, "%s", name);
    if (log) f->log = *log;
    f->logging_on = logging_on;
    blob b = {NULL, 0};
    char msg[768];
    int ok = read_file(resource_dir, &b, msg, sizeof msg) && load(f, &b, token, msg, sizeof msg) &&
             restart(f, msg, sizeof msg);
    free(b.buf);
    if (!ok) {
        early_error(log, nm, caller, "%s", msg);
        free_parts(f);
        free(f);
        return NULL;
    }
    fjf_debug(f, caller, "%d joints, T_s = %g s, %zu variables", f->n, f->T_s, f->n_vars);
    return f;
}

void fjf_free(fjf_inst *f) {
    if (!f) return;
    free_parts(f);
    free(f);
}

/* ------------------------------------------------------------------ the state machine */
static fjf_status wrong_mode(fjf_inst *f, const char *caller, const char *allowed) {
    return fjf_error(f, caller, "called in %s; allowed in %s", MODE_NAMES[f->mode], allowed);
}

fjf_status fjf_setup(fjf_inst *f, const char *caller, double t_start) {
    if (f->mode != MODE_INSTANTIATED) return wrong_mode(f, caller, "Instantiated");
    if (!isfinite(t_start)) return fjf_error(f, caller, "startTime = %g; allowed: a finite number", t_start);
    f->t_start = t_start;
    return FJF_OK;
}

fjf_status fjf_enter_init(fjf_inst *f, const char *caller) {
    if (f->mode != MODE_INSTANTIATED) return wrong_mode(f, caller, "Instantiated");
    char msg[512];
    if (!reset_data(f, msg, sizeof msg)) return fjf_error(f, caller, "%s", msg);
    f->mode = MODE_INIT;
    return FJF_OK;
}

fjf_status fjf_exit_init(fjf_inst *f, const char *caller) {
    if (f->mode != MODE_INIT) return wrong_mode(f, caller, "Initialization Mode");
    char msg[512];
    if (!reset_data(f, msg, sizeof msg)) return fjf_error(f, caller, "%s", msg);
    f->mode = MODE_STEP;
    fjf_debug(f, caller, "initialized at t = %g s", f->t_start);
    return FJF_OK;
}

fjf_status fjf_terminate(fjf_inst *f, const char *caller) {
    if (f->mode != MODE_STEP && f->mode != MODE_FAILED) return wrong_mode(f, caller, "Step Mode");
    f->mode = MODE_TERMINATED;
    return FJF_OK;
}

fjf_status fjf_reset(fjf_inst *f, const char *caller) {
    char msg[512];
    if (!restart(f, msg, sizeof msg)) return fjf_error(f, caller, "%s", msg);
    return FJF_OK;
}

double fjf_time(const fjf_inst *f) { return f->t_start + (double)f->d.k * f->T_s; }

int fjf_failed(const fjf_inst *f) { return f->mode == MODE_FAILED; }

/* ------------------------------------------------------------------ variables */
static const fjf_var *find(fjf_inst *f, uint32_t vr, size_t *i) {
    if (vr > f->max_vr || f->index[vr] < 0) return NULL;
    *i = (size_t)f->index[vr];
    return &f->vars[*i];
}

/* the record row of the sample at t_c: one sample of fj_step on a copy of the data */
static int peek(fjf_inst *f, const char *caller) {
    if (f->now_valid) return 1;
    memcpy(&f->d_peek, &f->d, sizeof f->d);
    f->d_peek.rec = f->row_now;
    f->d_peek.rec_capacity = 1;
    f->d_peek.rec_count = 0;
    const fj_status st = fj_step(&f->m, &f->d_peek, 1);
    if (f->d_peek.rec_count != 1) {
        fjf_error(f, caller, "the outputs at t = %g s could not be computed (core status %d)", fjf_time(f), (int)st);
        return 0;
    }
    f->now_valid = 1;
    return 1;
}

fjf_status fjf_get(fjf_inst *f, const char *caller, const uint32_t *vr, size_t nvr, double *v) {
    if (nvr == 0) return FJF_OK;
    if (!vr || !v) return fjf_error(f, caller, "valueReferences or values is NULL for %zu variables", nvr);
    for (size_t k = 0; k < nvr; ++k) {
        size_t i = 0;
        const fjf_var *x = find(f, vr[k], &i);
        if (!x) return fjf_error(f, caller, "valueReference %u is not a Float64 (Real) variable of this FMU", vr[k]);
        switch (x->kind) {
        case FJF_OUT_NOW:
            if (!peek(f, caller)) return FJF_ERROR;
            v[k] = f->row_now[x->where];
            break;
        case FJF_OUT_LAST: v[k] = f->have_last ? f->row_last[x->where] : 0.0; break;
        case FJF_OUT_DATA: v[k] = read_double(data_double(&f->d, x->where)); break;
        case FJF_TIME: v[k] = fjf_time(f); break;
        default: v[k] = f->values[i]; break;
        }
    }
    return FJF_OK;
}

fjf_status fjf_set(fjf_inst *f, const char *caller, const uint32_t *vr, size_t nvr, const double *v) {
    if (nvr == 0) return FJF_OK;
    if (!vr || !v) return fjf_error(f, caller, "valueReferences or values is NULL for %zu variables", nvr);
    if (f->mode == MODE_TERMINATED || f->mode == MODE_FAILED)
        return wrong_mode(f, caller, "Instantiated, Initialization Mode or Step Mode");
    int params = 0;
    /* everything is checked before anything changes */
    for (size_t k = 0; k < nvr; ++k) {
        size_t i = 0;
        const fjf_var *x = find(f, vr[k], &i);
        if (!x) return fjf_error(f, caller, "valueReference %u is not a Float64 (Real) variable of this FMU", vr[k]);
        if (x->kind >= FJF_OUT_NOW)
            return fjf_error(f, caller, "%s (valueReference %u) is %s; only inputs and parameters can be set",
                             x->name, vr[k], x->kind == FJF_TIME ? "the independent variable" : "an output");
        if (!isfinite(v[k])) {
            char b[32];
            return fjf_error(f, caller, "%s = %s; allowed: a finite number (the value was not taken)", x->name,
                             num(v[k], b, sizeof b));
        }
        params |= x->kind == FJF_PARAM;
    }
    if (params) {
        /* a copy of the model with the new parameter values must pass fj_model_init before it is taken */
        memcpy(&f->m_try, &f->m, sizeof f->m);
        for (size_t k = 0; k < nvr; ++k) {
            size_t i = 0;
            const fjf_var *x = find(f, vr[k], &i);
            if (x->kind == FJF_PARAM) write_double(model_double(&f->m_try, x->where), v[k]);
        }
        const fj_status st = fj_model_init(&f->m_try, &f->d_scratch);
        if (st != FJ_OK) {
            char core[160];
            core_message(&f->d_scratch.err, st, core, sizeof core);
            for (size_t k = 0; k < nvr; ++k) {
                size_t i = 0;
                const fjf_var *x = find(f, vr[k], &i);
                if (x->kind == FJF_PARAM)
                    return fjf_error(f, caller, "%s = %.17g: the core rejected the model: %s; the parameters keep "
                                     "their values", x->name, v[k], core);
            }
        }
        memcpy(&f->m, &f->m_try, sizeof f->m);
    }
    for (size_t k = 0; k < nvr; ++k) {
        size_t i = 0;
        const fjf_var *x = find(f, vr[k], &i);
        f->values[i] = v[k];
        if (x->kind == FJF_INPUT_MODEL) write_double(model_double(&f->m, x->where), v[k]);
        /* state and data inputs act on the run's data once it exists (from Initialization Mode on); before, the
         * reset at fmi*EnterInitializationMode applies them */
        if (f->mode == MODE_INSTANTIATED) continue;
        if (x->kind == FJF_INPUT_DATA) write_double(data_double(&f->d, x->where), v[k]);
        if (x->kind == FJF_INPUT_STATE) {
            f->d.x[x->where] = v[k];
            if (f->mode == MODE_INIT && x->also) f->d.x[x->also - 1] = v[k];
        }
    }
    f->now_valid = 0;
    return FJF_OK;
}

/* ------------------------------------------------------------------ stepping */
static const char *const STATE_NAMES[] = {"q", "q_dot", "theta", "theta_dot", "i_d", "i_q", "E_in", "E_loss"};
static const char *const FAIL_SOURCES[] = {"the state", "the reference", "the measurement", "the controller output"};

static fjf_status diverged(fjf_inst *f, const char *caller) {
    f->mode = MODE_FAILED;
    const int n = f->n, nx = (FJ_NX_PER_JOINT + FJ_NE_PER_JOINT) * n;
    int bad = -1;
    for (int i = 0; i < nx && bad < 0; ++i)
        if (!isfinite(f->d.fail_x[i])) bad = i;
    const int src = f->d.fail_src >= 0 && f->d.fail_src <= 3 ? f->d.fail_src : 0;
    char b1[32], b2[32];
    if (bad >= 0)
        return fjf_error(f, caller, "the simulation diverged at t = %.9g s: %s_%d = %s is not finite (one sample "
                         "earlier: %s); reset the FMU", f->t_start + f->d.fail_t, STATE_NAMES[bad / n], bad % n + 1,
                         num(f->d.fail_x[bad], b1, sizeof b1), num(f->d.fail_x_prev[bad], b2, sizeof b2));
    return fjf_error(f, caller, "the simulation diverged at t = %.9g s: %s was not finite; reset the FMU",
                     f->t_start + f->d.fail_t, FAIL_SOURCES[src]);
}

static fjf_status step_status(fjf_inst *f, const char *caller, fj_status st) {
    if (st == FJ_OK) return FJF_OK;
    if (st == FJ_ENONFINITE) return diverged(f, caller);
    f->mode = MODE_FAILED;
    char core[160];
    core_message(&f->d.err, st, core, sizeof core);
    return fjf_error(f, caller, "the core stopped: %s", core);
}

fjf_status fjf_do_step(fjf_inst *f, const char *caller, double t, double h) {
    if (f->mode != MODE_STEP) {
        if (f->mode == MODE_INSTANTIATED || f->mode == MODE_INIT)
            return fjf_error(f, caller, "called in %s: initialize first (EnterInitializationMode, "
                             "ExitInitializationMode)", MODE_NAMES[f->mode]);
        return wrong_mode(f, caller, "Step Mode");
    }
    const double t_now = fjf_time(f);
    if (!isfinite(t) || fabs(t - t_now) > 1e-6 * f->T_s + 1e-12 * fabs(t_now))
        return fjf_error(f, caller, "currentCommunicationPoint = %.17g s, but the FMU is at t = %.17g s (a step "
                         "starts where the last one ended)", t, t_now);
    if (!(h > 0.0) || !isfinite(h))
        return fjf_error(f, caller, "communicationStepSize = %g s; allowed: a positive whole number of samples "
                         "(T_s = %g s)", h, f->T_s);
    const double r = h / f->T_s;
    const double nr = floor(r + 0.5);
    if (nr < 1.0 || fabs(r - nr) > 1e-6 || nr > 9.0e15) {
        const double lo = floor(r) < 1.0 ? 1.0 : floor(r);
        return fjf_error(f, caller, "communicationStepSize = %.9g s is %.9g samples of T_s = %g s; allowed: a "
                         "whole number >= 1 of samples (e.g. %.9g s or %.9g s)", h, r, f->T_s, lo * f->T_s,
                         (lo + 1.0) * f->T_s);
    }
    const int64_t ns = (int64_t)nr;
    /* all but the last sample unrecorded, the last one into row_last */
    no_records(&f->d);
    fj_status st = FJ_OK;
    if (ns > 1) st = fj_step(&f->m, &f->d, ns - 1);
    if (st == FJ_OK) {
        f->d.rec = f->row_last;
        f->d.rec_capacity = 1;
        f->d.rec_count = 0;
        st = fj_step(&f->m, &f->d, 1);
        f->have_last = f->d.rec_count == 1;
        no_records(&f->d);
    }
    f->now_valid = 0;
    return step_status(f, caller, st);
}
