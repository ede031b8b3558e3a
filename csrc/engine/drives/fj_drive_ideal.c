/* Drive kind "ideal": ideal joint-torque tracking, tau = tau_d exactly (docs/task.md §5). Not a drive one can build:
 * the reference against which the task layer is checked in the rigid limit. The engine makes its joint an ideal
 * torque source (fj_plant_set_ideal: the motor and electrics take no part, theta = q + tau_d / k at every sample);
 * the drive itself commands zero volts through the averaged inverter. No parameters, no state. */
#include "fj_drive_impl.h"

#ifndef FJC_SINGLE_PRECISION
FJ_DRIVE(ideal) = {"ideal", FJ_OUT_DQ, 1, 0, NULL, NULL, fj_drive_zero_init, NULL, fj_drive_zero_step};
#endif
