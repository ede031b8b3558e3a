/* What the Python front asks the library about itself: struct sizes (to check the ABI at import) and the version
 * (checked against the package's). The drive table's queries are in fj_drive.c. */
#include "fj_engine_impl.h"
#include "fj_batch.h"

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
    case 8: return (int64_t)sizeof(fj_inverter);
    case 9: return (int64_t)sizeof(fj_cmd);
    case 10: return (int64_t)sizeof(fj_batch);
    default: return -1;
    }
}

const char *fj_version(void) { return FJ_VERSION_STRING; }
