/* Inverter loss model of one joint's two-level three-phase inverter (docs/drives.md §3). cffi rules as in fj.h.
 * Every leg conducts its phase current i_k through one device at a time (switch or diode, the same model):
 *   conduction   P_c = sum_k (V_0 + r_on |i_k|) |i_k|
 *   switching    E = E_sw (U_dc / U_ref) (|i_k| / I_ref) per transition of leg k,  U_dc = 2 U0.
 * All zero (the default of a zeroed model): no losses. */
#ifndef FJ_INVERTER_H
#define FJ_INVERTER_H

typedef struct {
    double V0;     /* device threshold voltage [V], >= 0 */
    double r_on;   /* device on-state resistance [ohm], >= 0 */
    double E_sw;   /* switching energy per transition (turn-on + turn-off share) at U_ref, I_ref [J], >= 0 */
    double U_ref;  /* DC-link voltage of E_sw [V], > 0 when E_sw > 0 */
    double I_ref;  /* current of E_sw [A], > 0 when E_sw > 0 */
} fj_inverter_loss;

#endif
