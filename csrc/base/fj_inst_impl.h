/* The scalar instance of the simulator's formula templates (internal; docs/batch.md §2).
 *
 * A formula that both the scalar engine and the batched lanes compute is written once, in a template header
 * (a *_tpl_impl.h without an include guard), in terms of the macros below; the template is then included once per
 * value type: here for double (the names are the plain ones: FJ_VN(fj_motor_rows) is fj_motor_rows), and in a lane
 * unit for the lane vectors of fj_lanes_impl.h (FJ_VN(fj_motor_rows) is fj_motor_rows_lanes). The C operators
 * + - * / and the comparisons work on both types, so the arithmetic reads as plain C; only the few things that
 * differ go through a macro:
 *   FJ_V              the value type (double; a vector of lanes)
 *   FJ_VB             the type of a comparison (int; a lane mask)
 *   FJ_VN(name)       the instance's name of a function
 *   FJ_VT(type)       the instance's type of a struct whose fields are values (fj_plant_coeffs; its lane image)
 *   FJ_VC(x)          the constant x as a value
 *   FJ_VSEL(b, x, y)  b ? x : y
 *   FJ_VNOT(b)        !b
 *   FJ_VABS(x)        |x|
 *   FJ_VWHERE(b, lhs, rhs)  if (b) lhs = rhs;  (lanes: in the lanes of b)
 *   FJ_VSCALAR_ONLY(...)  the statements given in the scalar instance, nothing in the lanes' (for what the lanes
 *                     refuse, fj_batch_supports: ideal drives)
 *   FJ_VINLINE        the inlining of a template function (scalar: the compiler's choice, as before the templates;
 *                     lanes: always, so that no call spills the vector registers)
 * Templates include what they call; a template header may be included in one unit once per instance. */
#ifndef FJ_INST_IMPL_H
#define FJ_INST_IMPL_H
#include <math.h>

#define FJ_SCALAR_V double
#define FJ_SCALAR_VB int
#define FJ_SCALAR_VN(name) name
#define FJ_SCALAR_VT(type) type
#define FJ_SCALAR_VC(x) (x)
#define FJ_SCALAR_VSEL(b, x, y) ((b) ? (x) : (y))
#define FJ_SCALAR_VNOT(b) (!(b))
#define FJ_SCALAR_VABS(x) fabs(x)
#define FJ_SCALAR_VINLINE
#define FJ_SCALAR_VWHERE(b, lhs, rhs) \
    do {                              \
        if (b) (lhs) = (rhs);         \
    } while (0)

#endif

/* (re)select the scalar instance: include this header again before a template (outside the guard on purpose) */
#undef FJ_V
#undef FJ_VB
#undef FJ_VN
#undef FJ_VT
#undef FJ_VC
#undef FJ_VSEL
#undef FJ_VNOT
#undef FJ_VABS
#undef FJ_VWHERE
#undef FJ_VSCALAR_ONLY
#undef FJ_VINLINE
#define FJ_V FJ_SCALAR_V
#define FJ_VB FJ_SCALAR_VB
#define FJ_VN FJ_SCALAR_VN
#define FJ_VT FJ_SCALAR_VT
#define FJ_VC FJ_SCALAR_VC
#define FJ_VSEL FJ_SCALAR_VSEL
#define FJ_VNOT FJ_SCALAR_VNOT
#define FJ_VABS FJ_SCALAR_VABS
#define FJ_VWHERE FJ_SCALAR_VWHERE
#define FJ_VSCALAR_ONLY(...) __VA_ARGS__
#define FJ_VINLINE FJ_SCALAR_VINLINE
