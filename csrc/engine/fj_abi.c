/* What the Python front asks the library about itself: struct sizes (to check the ABI at import), the version,
 * and the drive table's names and properties (so Python never keeps a copy of the kind codes). */
#include "fj_engine_impl.h"
#include <string.h>

#ifndef FJ_VERSION_STRING
#error "FJ_VERSION_STRING must be defined by the build (from pyproject.toml)"
#endif

int64_t fj_sizeof(int which) {
    switch (which) {
    case 0: return (int64_t)sizeof(fj_model);
    case 1: return (int64_t)sizeof(fj_data);
    case 2: return (int64_t)sizeof(fjc_meas);
    case 3: return (int64_t)sizeof(fjc_out);
    case 4: return (int64_t)sizeof(fj_drive);
    case 5: return (int64_t)sizeof(fj_ref);
    case 6: return (int64_t)sizeof(fj_plant);
    case 7: return (int64_t)sizeof(fj_sensing);
    default: return -1;
    }
}

const char *fj_version(void) { return FJ_VERSION_STRING; }

int fj_drive_count(void) { return fj_drive_table_size; }

const char *fj_drive_name(int kind) {
    const fj_drive_def *def = fj_drive_def_of(kind);
    return def ? def->name : NULL;
}

int fj_drive_output_of(int kind) {
    const fj_drive_def *def = fj_drive_def_of(kind);
    return def ? def->output : -1;
}

int fj_drive_closed_loop(int kind) {
    const fj_drive_def *def = fj_drive_def_of(kind);
    return def ? def->closed_loop : -1;
}

int fj_drive_find(const char *name) {
    if (!name) return -1;
    for (int i = 0; i < fj_drive_table_size; ++i)
        if (strcmp(fj_drive_table[i]->name, name) == 0) return i;
    return -1;
}
