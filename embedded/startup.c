/* Bare-metal start for QEMU's MPS2 boards (AN386 Cortex-M4, AN500 Cortex-M7): the vector table, the reset handler
 * (FPU on, .bss cleared, semihosting handles opened, main, exit through semihosting). Code and read-only data sit
 * at 0x00000000, data, heap and stack in the SRAM at 0x20000000 (embedded/mps2.ld); QEMU loads every ELF segment at
 * its address, so nothing is copied. */
#include <stdint.h>
#include <stdlib.h>

extern uint32_t __bss_start__, __bss_end__, __stack_top;
extern void initialise_monitor_handles(void);
extern int main(int, char **);

void reset_handler(void);
static void fault_handler(void) {
#ifdef FJC_SIZE_ONLY
    for (;;) {
    }
#else
    exit(3); /* a fault ends the run with a non-zero status instead of hanging QEMU */
#endif
}

__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))(uintptr_t)&__stack_top, reset_handler, fault_handler, fault_handler, fault_handler,
    fault_handler, fault_handler, 0, 0, 0, 0, fault_handler, fault_handler, 0, fault_handler, fault_handler};

void reset_handler(void) {
#if defined(__ARM_FP)
    /* CPACR: full access to CP10 and CP11 before the first floating-point instruction */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm volatile("dsb\n isb" ::: "memory");
#endif
    for (uint32_t *p = &__bss_start__; p < &__bss_end__; ++p) *p = 0u;
#ifdef FJC_SIZE_ONLY
    /* the size programs (size_main.c): no semihosting, no C library start-up */
    (void)main(0, 0);
    for (;;) {
    }
#else
    initialise_monitor_handles();
    static char name[] = "fjc_runner";
    static char *argv[] = {name, 0};
    exit(main(1, argv));
#endif
}
