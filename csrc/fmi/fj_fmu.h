/* The FMU wrapper around the public stepping API (csrc/fmi/, docs/fmi.md): the part that does not depend on the FMI
 * version. fj_fmi3.c and fj_fmi2.c map the FMI 3.0 and 2.0 calls onto it; an FMU is built from the core's sources,
 * this file's fj_fmu.c and one of them. It uses only the simulator's public header (fj.h): everything that depends on
 * the layout of fj_model and fj_data beyond the public entry points (where a tunable parameter, an input, an output
 * lives) was computed by the exporter through cffi and comes from the FMU's resources.
 *
 * resources/flexjoint.bin, little-endian, written by src/flexjoint/export/resources.py:
 *   header, FJF_HEADER_BYTES:
 *     0   char[8]   magic "FJFMURES"
 *     8   u32       format, FJF_FORMAT
 *     12  u32       header bytes, FJF_HEADER_BYTES
 *     16  u64       file bytes
 *     24  u64       checksum: 64-bit FNV-1a of the bytes from offset 32 to the end
 *     32  char[32]  fj_version() of the exporting core, NUL-padded
 *     64  char[64]  instantiation token (the modelDescription's instantiationToken / guid), NUL-padded
 *     128 u64       sizeof(fj_model) of the exporting core      136 u64  sizeof(fj_data)
 *     144 u32       FJ_NREC                                     148 u32  n, the joints
 *     152 f64       T_s [s]
 *     160 u64, u64  model: offset, bytes (the fj_model as the exporter filled it and fj_model_init accepted it)
 *     176 u64, u64  tables: offset, bytes (the arrays the model's pointers point into, 8-byte aligned)
 *     192 u64, u64  relocations: offset, count; each two u64: the model offset of a pointer, its target's offset in
 *                   the tables (set at load: the pointers of the exporting process mean nothing here)
 *     208 u64, u64  variables: offset, count of FJF_VAR_BYTES records
 *     224 u64, u64  initial state: offset, count of doubles (6 n: fj_data_reset's x0)
 *   variable record, FJF_VAR_BYTES:
 *     0 u32 value reference, 4 u32 kind (fjf_kind), 8 u64 where (see fjf_kind), 16 f64 start,
 *     24 u64 also: FJF_INPUT_STATE only, 0 or 1 + a second index in x that takes the same value at initialization,
 *     32 char[96] name, NUL-terminated */
#ifndef FJ_FMU_H
#define FJ_FMU_H

#include <stddef.h>
#include <stdint.h>

#define FJF_FORMAT 1
#define FJF_HEADER_BYTES 256
#define FJF_VAR_BYTES 128
#define FJF_NAME_BYTES 96
#define FJF_RESOURCE_FILE "flexjoint.bin"

typedef enum {
    FJF_PARAM = 1,        /* tunable parameter: the double at byte offset `where` of fj_model; a new value is taken
                           * only if fj_model_init accepts the model with it */
    FJF_INPUT_DATA = 2,   /* input: the double at byte offset `where` of fj_data (e.g. ref_ext), held until set */
    FJF_INPUT_MODEL = 3,  /* input: the double at byte offset `where` of fj_model (e.g. arm.qdd_ext), not validated */
    FJF_INPUT_STATE = 4,  /* input: the state x[where] (public layout), set at each communication point */
    FJF_OUT_NOW = 5,      /* output: entry `where` of the record row of the sample at t_c (the state at t_c) */
    FJF_OUT_LAST = 6,     /* output: entry `where` of the record row of the last sample [t_c - T_s, t_c); 0 before */
    FJF_OUT_DATA = 7,     /* output: the double at byte offset `where` of fj_data */
    FJF_TIME = 8          /* the independent variable (FMI 3) */
} fjf_kind;

/* numerically the fmi2Status and fmi3Status codes */
typedef enum { FJF_OK = 0, FJF_WARNING = 1, FJF_DISCARD = 2, FJF_ERROR = 3, FJF_FATAL = 4 } fjf_status;

/* The host's logger, behind a version-specific adapter fn (cb: the host's callback, env: its environment). */
typedef struct fjf_logger {
    void (*fn)(const struct fjf_logger *lg, const char *instance, int status, const char *category,
               const char *message);
    void (*cb)(void);
    void *env;
} fjf_logger;

typedef struct fjf_inst fjf_inst;

/* Reads and checks resource_dir/flexjoint.bin against this binary and the token, initialises model and data.
 * NULL (with the reason logged) on any failure. `caller` names the FMI function in messages. */
fjf_inst *fjf_instantiate(const char *caller, const char *name, const char *token, const char *resource_dir,
                          const fjf_logger *log, int logging_on);
void fjf_free(fjf_inst *f);
void fjf_set_logging(fjf_inst *f, int on);
/* Logs "caller: message" as an error and returns FJF_ERROR (printf format). */
fjf_status fjf_error(fjf_inst *f, const char *caller, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* A debug message, logged only with logging on. */
void fjf_debug(fjf_inst *f, const char *caller, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

fjf_status fjf_setup(fjf_inst *f, const char *caller, double t_start); /* the start time, before initialization */
fjf_status fjf_enter_init(fjf_inst *f, const char *caller);
fjf_status fjf_exit_init(fjf_inst *f, const char *caller);
fjf_status fjf_get(fjf_inst *f, const char *caller, const uint32_t *vr, size_t nvr, double *v);
fjf_status fjf_set(fjf_inst *f, const char *caller, const uint32_t *vr, size_t nvr, const double *v);
fjf_status fjf_do_step(fjf_inst *f, const char *caller, double t, double h);
fjf_status fjf_terminate(fjf_inst *f, const char *caller);
fjf_status fjf_reset(fjf_inst *f, const char *caller);
/* the time of the last communication point [s] (the start time before the first step) */
double fjf_time(const fjf_inst *f);
/* 1 after the run diverged or a step failed (only get, reset, terminate and free remain) */
int fjf_failed(const fjf_inst *f);

#endif
