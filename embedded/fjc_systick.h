/* Instruction counting on QEMU's MPS2 boards, shared by the vector runners (fjc_runner.c, fjc_user_runner.c;
 * docs/embedded.md §2): under `-icount shift=0` every guest instruction advances the virtual clock by 1 ns, SysTick
 * counts the board's clock, and a loop of known length calibrates instructions per tick. On the host (no
 * FJC_RUNNER_MCU) the functions do nothing. */
#ifndef FJC_SYSTICK_H
#define FJC_SYSTICK_H

#include <stdint.h>

#ifdef FJC_RUNNER_MCU
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
static void tick_start(void) {
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u; /* enable, processor clock, no interrupt */
}
static uint32_t tick_now(void) { return SYST_CVR; }
/* elapsed SysTick ticks from a to b (24-bit down counter; the timed loops stay well below one wrap) */
static uint32_t tick_diff(uint32_t a, uint32_t b) { return (a - b) & 0x00FFFFFFu; }
/* 2 n + 1 instructions (subs + bne per iteration, the mov): calibrates instructions per tick under -icount */
static void __attribute__((noinline)) known_loop(uint32_t n) {
    __asm volatile("mov r0, %0\n1: subs r0, r0, #1\n bne 1b\n" : : "r"(n) : "r0", "cc");
}
#else
static void tick_start(void) {}
static uint32_t tick_now(void) { return 0u; }
static uint32_t tick_diff(uint32_t a, uint32_t b) { return a - b; }
static void known_loop(uint32_t n) { (void)n; }
#endif

#endif
