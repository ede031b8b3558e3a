/* Selects the lane instance of the formula templates (internal; fj_inst_impl.h describes the macros, FJ_VN(name)
 * is name##_lanes; the controller library's FJC_ family likewise). Needs fj_lanes_impl.h; outside any include guard
 * on purpose: a lane unit includes it again before its templates, after headers that selected the scalar one. */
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
#define FJ_V fj_vd
#define FJ_VB fj_vm
#define FJ_VN(name) name##_lanes
#define FJ_VT(type) type##_lanes
#define FJ_VC(x) fj_vsplat(x)
#define FJ_VSEL(b, x, y) fj_vsel((b), (x), (y))
#define FJ_VNOT(b) (~(b))
#define FJ_VABS(x) fj_vabs(x)
#define FJ_VWHERE(b, lhs, rhs) ((lhs) = fj_vsel((b), (rhs), (lhs)))
#define FJ_VSCALAR_ONLY(...)
#define FJ_VINLINE FJ_ALWAYS_INLINE
/* the controller library's templates (the *_tpl_impl.h of csrc/ctrl) use the same scheme with the prefix FJC_ */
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
#define FJC_V fj_vd
#define FJC_VB fj_vm
#define FJC_VS fj_vd /* a phase switch state: +1.0 or -1.0 per lane */
#define FJC_VN(name) name##_lanes
#define FJC_VT(type) type##_lanes
#define FJC_VC(x) fj_vsplat(x)
#define FJC_VSEL(b, x, y) fj_vsel((b), (x), (y))
#define FJC_VSWITCH(b) fj_vsel((b), fj_vsplat(-1.0), fj_vsplat(1.0))
#define FJC_VTANH(x) fj_vtanh(x)
#define FJC_VINLINE FJ_ALWAYS_INLINE
