/* docs/drives.md §1: sine-triangle and SVPWM (min-max injection) duties, over-modulation, dead-time compensation. */
#include "fjc_pwm.h"
#include "fjc_transform_impl.h"

static fjc_real clip01(fjc_real x) { return x < FJC_R(0.0) ? FJC_R(0.0) : (x > FJC_R(1.0) ? FJC_R(1.0) : x); }

int fjc_modulate(int mode, fjc_real u_alpha, fjc_real u_beta, fjc_real U0, fjc_real duty[3]) {
    fjc_real u[3];
    fjc_inv_clarke(u_alpha, u_beta, u);
    fjc_real hi = u[0], lo = u[0];
    for (int k = 1; k < 3; ++k) {
        hi = u[k] > hi ? u[k] : hi;
        lo = u[k] < lo ? u[k] : lo;
    }
    int over = 0;
    fjc_real zero = FJC_R(0.0), scale = FJC_R(1.0);
    if (mode == FJC_MOD_SVPWM) {
        /* u_k - (max + min)/2 spans [-(max - min)/2, (max - min)/2]: inside [-U0, U0] iff max - min <= 2 U0 */
        const fjc_real span = hi - lo;
        if (span > FJC_R(2.0) * U0) {
            scale = FJC_R(2.0) * U0 / span;
            over = 1;
        }
        zero = FJC_R(-0.5) * (hi + lo) * scale;
    } else {
        const fjc_real peak = FJC_FABS(hi) > FJC_FABS(lo) ? FJC_FABS(hi) : FJC_FABS(lo);
        if (peak > U0) {
            scale = U0 / peak;
            over = 1;
        }
    }
    const fjc_real half_inv = FJC_R(0.5) / U0;
    for (int k = 0; k < 3; ++k) duty[k] = clip01(FJC_R(0.5) + (u[k] * scale + zero) * half_inv);
    return over;
}

fjc_real fjc_mod_linear_limit(int mode, fjc_real U0) {
    return mode == FJC_MOD_SVPWM ? U0 / FJC_SQRT3_2 : U0;
}

void fjc_deadtime_comp(const fjc_real i_phase[3], fjc_real td_fpwm, fjc_real duty[3]) {
    for (int k = 0; k < 3; ++k) {
        if (i_phase[k] > FJC_R(0.0)) duty[k] = clip01(duty[k] + td_fpwm);
        else if (i_phase[k] < FJC_R(0.0)) duty[k] = clip01(duty[k] - td_fpwm);
    }
}
