/*
 * Start-up code for the test programs on QEMU's MPS2 boards (AN386 Cortex-M4F, AN385
 * Cortex-M3 running ARMv6-M code): a vector table at address 0, a reset handler that
 * enables the FPU when there is one, clears .bss, opens semihosting and exits with
 * main's status (QEMU passes it on). docs/pdecore.md, "Targets", says what QEMU needs.
 */
#include <stdint.h>
#include <stdlib.h>
#include <stdio.h>

extern uint32_t __bss_start__, __bss_end__, __stack_top;
extern int main(void);
extern void initialise_monitor_handles(void);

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
