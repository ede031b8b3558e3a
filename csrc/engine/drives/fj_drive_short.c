/* Drive kind "short": u_d = u_q = 0, all three phases on the same rail (short-circuit braking: the back-EMF drives
 * the current through R and L only). No parameters, no state. */
#include "fj_drive_impl.h"

#ifndef FJC_SINGLE_PRECISION
FJ_DRIVE(short) = {"short", FJ_OUT_DQ, 0, 0, NULL, NULL, fj_drive_zero_init, NULL, fj_drive_zero_step};
#endif
