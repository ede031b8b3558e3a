/* The scalar instance (fjc_real) of the controller library's formula templates (internal; docs/batch.md §2).
 *
 * A law that the simulator's batched lanes also compute is written once, in a template header (*_tpl_impl.h,
 * without an include guard), in terms of the macros below, and included once per value type: here for fjc_real
 * (double, or float in the single-precision build; the names are the plain ones), in the simulator's lane units for
 * its lane vectors (csrc/base/fj_lanes_impl.h). The C operators work on both types, so the laws read as plain C;
 *   FJC_V             the value type            FJC_VB   the type of a comparison
 *   FJC_VS            a phase switch state (int8_t here)
 *   FJC_VN(name)      the instance's name of a function
 *   FJC_VT(type)      the instance's type of a struct of values (fjc_meas, fjc_sme_params, ...)
 *   FJC_VC(x)         the constant x as a value
 *   FJC_VSEL(b, x, y) b ? x : y
 *   FJC_VSWITCH(b)    the switch state -1 where b, else +1
 *   FJC_VTANH(x)      tanh (the precision's own, FJC_TANH)
 *   FJC_VINLINE       the inlining of a template function (empty here: the compiler's choice)
 * Included again before each template (outside the include guard on purpose: it selects the scalar instance). */
#include "fjc_math_impl.h"
#undef FJC_V
#undef FJC_VB
#undef FJC_VS
#undef FJC_VN
#undef FJC_VT
#undef FJC_VC
#undef FJC_VSEL
#undef FJC_VSWITCH
#undef FJC_VTANH
#undef FJC_VINLINE
#define FJC_V fjc_real
#define FJC_VB int
#define FJC_VS int8_t
#define FJC_VN(name) name
#define FJC_VT(type) type
#define FJC_VC(x) (x)
#define FJC_VSEL(b, x, y) ((b) ? (x) : (y))
#define FJC_VSWITCH(b) ((int8_t)((b) ? -1 : 1))
#define FJC_VTANH(x) FJC_TANH(x)
#define FJC_VINLINE
