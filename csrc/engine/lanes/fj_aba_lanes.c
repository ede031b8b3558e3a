/* The serial arm's articulated-body algorithm (every axis +z, the form flexjoint.Arm.from_urdf gives) for the
 * batched lanes: the template csrc/dyn/fj_serial_aba_z_tpl_impl.h, which the scalar engine instantiates for double,
 * on lane vectors (docs/batch.md §3). Compiled once per instruction set with the lane kernel; in its own unit, since
 * the template's helpers have plain names (v3, mk, add, ...). */
#include "fj_lanes_model_impl.h"

enum { N = FJ_MAX_JOINTS };
#include "fj_lanes_inst_impl.h"
#include "fj_serial_ops_tpl_impl.h"
#include "fj_serial_aba_z_tpl_impl.h"

void FJ_LSYM(fj_serial_aba_z_lanes)(const fj_arm_lanes *a, const fj_arm *as, const fj_vd *sq, const fj_vd *cq,
                                     const fj_vd *qd, const fj_vd *tau, const fj_vd *F, fj_vd *qdd) {
    /* q itself is not read when sin/cos of q are given */
    fj_serial_aba_z_impl(as, a, sq, sq, cq, qd, tau, F, qdd);
}
