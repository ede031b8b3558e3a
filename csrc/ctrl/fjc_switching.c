/* docs/controllers.md §0: the sliding-mode phase switching law (paper eq. 26-28, 31-32); the law itself is the
 * template fjc_switching_tpl_impl.h, shared with the simulator's batched lanes. */
#include "fjc_switching.h"
#include "fjc_transform_impl.h"
#include "fjc_inst_impl.h"
#include "fjc_switching_tpl_impl.h"

void fjc_switching_law(fjc_real sigma_d, fjc_real sigma_q, fjc_real cos_e, fjc_real sin_e, int8_t s[3]) {
    fjc_switching_law_impl(sigma_d, sigma_q, cos_e, sin_e, s);
}
