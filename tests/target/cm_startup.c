/*
 * Start-up code for the test programs on QEMU's MPS2 boards (AN386 Cortex-M4F, AN385
 * Cortex-M3 running ARMv6-M code): a vector table at address 0, a reset handler that
 * enables the FPU when there is one, paints the stack region, clears .bss, opens
 * semihosting and exits with main's status (QEMU passes it on). docs/pdecore.md, "Targets",
 * says what QEMU needs.
 *
 * Stack painting: the reset handler fills the stack region (cm.ld: __stack_limit up to
 * just below its own frame) with a pattern; cm_stack_used() finds the lowest word that
 * no longer holds it, so a program can state the deepest stack it reached.
 */
#include <stdint.h>
#include <stdlib.h>
#include <stdio.h>

extern uint32_t __bss_start__, __bss_end__, __stack_top, __stack_limit;
extern int main(void);
extern void initialise_monitor_handles(void);
unsigned long cm_stack_used(void);

#define CM_STACK_PAINT 0x5AC3A55Cu

unsigned long cm_stack_used(void)
{
    const volatile uint32_t *p = &__stack_limit;
    while (p < &__stack_top && *p == CM_STACK_PAINT) {
        p++;
    }
    return (unsigned long)((const uint8_t *)&__stack_top - (const volatile uint8_t *)p);
}

void _init(void) {}
void _fini(void) {}

static void fault_handler(void)
{
    printf("[  FAILED  ] hard fault\n");
    exit(3);
}

void reset_handler(void)
{
#if defined(__ARM_FP)
    volatile uint32_t *cpacr = (volatile uint32_t *)0xE000ED88u;
    *cpacr |= 0xFu << 20;
    __asm volatile("dsb\n\tisb" ::: "memory");
#endif
    {
        uint32_t sp;
        __asm volatile("mov %0, sp" : "=r"(sp));
        /* up to 64 bytes below this frame: the loop's own registers are never spilled */
        for (volatile uint32_t *p = &__stack_limit; (uintptr_t)p < sp - 64u; p++) {
            *p = CM_STACK_PAINT;
        }
    }
    for (uint32_t *p = &__bss_start__; p < &__bss_end__; p++) {
        *p = 0;
    }
    initialise_monitor_handles();
    exit(main());
}

__attribute__((section(".vectors"), used))
const void *const vector_table[16] = {
    &__stack_top,
    (const void *)reset_handler,
    (const void *)fault_handler, /* NMI */
    (const void *)fault_handler, /* HardFault */
    (const void *)fault_handler, /* MemManage */
    (const void *)fault_handler, /* BusFault */
    (const void *)fault_handler, /* UsageFault */
    0, 0, 0, 0,
    (const void *)fault_handler, /* SVC */
    (const void *)fault_handler, /* DebugMon */
    0,
    (const void *)fault_handler, /* PendSV */
    (const void *)fault_handler, /* SysTick */
};
