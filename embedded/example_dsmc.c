/* A complete example (docs/embedded.md §1): the paper's DSMC on a Cortex-M4F, one joint, in single precision.
 *
 *   arm-none-eabi-gcc -std=c99 -O2 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard \
 *       -DFJC_SINGLE_PRECISION -Icsrc/ctrl -c embedded/example_dsmc.c csrc/ctrl/fjc_dsmc.c csrc/ctrl/fjc_switching.c
 *
 * The three board functions at the top are what an application supplies (here: stubs, so that the file compiles
 * and links as it is): the sampled measurements, the reference, and the gate outputs. control_isr() is what the
 * sample-time interrupt (a timer at 1 / T_s) calls. */
#include <math.h>
#include <stdint.h>

#include "fjc_dsmc.h"

/* ---- board: replace these three ------------------------------------------------------------------------------ */
/* the joint torque and its two derivatives (sensor + differentiator), i_d (ADCs + Park), the electrical angle */
static void board_measure(fjc_meas *m) {
    m->tau = 0.0f, m->tau_dot = 0.0f, m->tau_ddot = 0.0f;
    m->i_d = 0.0f, m->i_q = 0.0f;
    m->theta_e = 0.0f;
}
/* the torque reference and its first two derivatives at this sample */
static void board_reference(fjc_ref *r) { r->tau_d = 10.0f, r->tau_d_dot = 0.0f, r->tau_d_ddot = 0.0f, r->tau_d_dddot = 0.0f; }
/* the three half-bridges: s_k = +1 high side on, -1 low side on */
static volatile int8_t gate[3];
static void board_gates(const int8_t s[3]) { gate[0] = s[0], gate[1] = s[1], gate[2] = s[2]; }

/* ---- the controller ------------------------------------------------------------------------------------------ */
static fjc_dsmc_params params = {20000.0f, 200.0f, 3.84e5f, 50e-6f}; /* c0, c1, kappa, T_s: the paper's gains */
static fjc_dsmc_coeffs coeffs;
static fjc_dsmc_state state;

/* once, before the timer starts: validates the parameters (FJC_EARG: a field out of range) */
int control_init(void) {
    if (fjc_dsmc_init(&params, &coeffs) != FJC_OK) return -1;
    fjc_dsmc_reset(&state);
    return 0;
}

/* every T_s */
void control_isr(void) {
    fjc_meas m;
    fjc_out out;
    board_measure(&m);
    board_reference(&m.ref);
    m.cos_e = cosf(m.theta_e); /* once per sample; a table or a CORDIC unit in a real drive */
    m.sin_e = sinf(m.theta_e);
    fjc_dsmc_step(&params, &coeffs, &state, &m, &out);
    board_gates(out.s);
}

int main(void) {
    if (control_init() != 0) return 1;
    for (int k = 0; k < 1000; ++k) control_isr(); /* stands in for the timer interrupt */
    return gate[0] == 0;
}
