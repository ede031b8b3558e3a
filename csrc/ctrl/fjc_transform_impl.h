/* Clarke and Park transforms (amplitude-invariant), the only copy in flexjoint: the controllers, the inverter
 * models, the sensors and the recorder all use these. Inline, so that the simulator's hot path and an MCU build
 * pay no call. Angles enter as c = cos theta_e, s = sin theta_e; the three phases sit at
 * theta_1 = theta_e, theta_{2,3} = theta_e -/+ 2 pi/3, so that
 *   cos theta_{2,3} = -c/2 +/- r3 s,   sin theta_{2,3} = -s/2 -/+ r3 c,   r3 = sqrt(3)/2.
 * The formulas are the template fjc_transform_tpl_impl.h, instantiated here for fjc_real (fjc_park, fjc_inv_park,
 * fjc_inv_clarke) and by the simulator's batched lanes for its lane vectors. */
#ifndef FJC_TRANSFORM_H
#define FJC_TRANSFORM_H

#include "fjc_math_impl.h"

#define FJC_SQRT3_2 FJC_R(0.86602540378443864676)

#include "fjc_inst_impl.h"
#include "fjc_transform_tpl_impl.h"

#endif
