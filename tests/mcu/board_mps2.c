/*
 * board_mps2.c - start-up and board support of the self-test on the MPS2 boards
 * (qemu-system-arm -M mps2-an500: Cortex-M7; -M mps2-an386: Cortex-M4; board.h).
 *
 * The vector table (initial stack pointer, reset, faults) is the first thing in the image
 * (tests/mcu/mps2.ld), which QEMU loads at address 0. Reset: FPU on (CP10/CP11 full
 * access), .data copied from its load address, .bss zeroed, newlib's semihosting handles
 * opened (librdimon), main, exit() through semihosting (SYS_EXIT). A fault prints its
 * name and exits with an error through SYS_EXIT.
 *
 * Ticks: SysTick on the processor clock, free running over 24 bits. Under QEMU with
 * -icount shift=0 each instruction advances the virtual clock by 1 ns, so a tick of the
 * 25 MHz MPS2 system clock is 40 instructions; selftest.c measures the ratio with
 * board_spin, whose instruction count is known, rather than assuming it.
 */
#include <stdint.h>
#include <stdlib.h>

#include "board.h"

const char board_name[] = "mps2";
const int board_counts = 1;
const int board_tick_bits = 24;

#define REG(addr) (*(volatile uint32_t *)(addr))
#define SCB_CPACR  REG(0xE000ED88u)
#define SYST_CSR   REG(0xE000E010u)
#define SYST_RVR   REG(0xE000E014u)
#define SYST_CVR   REG(0xE000E018u)

/* semihosting (ARM DUI 0471): SYS_WRITE0 and SYS_EXIT with an ADP_Stopped_* reason */
#define SH_WRITE0 0x04u
#define SH_EXIT   0x18u
#define ADP_RUNTIME_ERROR 0x20023u

extern uint32_t __data_load__, __data_start__, __data_end__, __bss_start__, __bss_end__, __stack_top__;
extern void initialise_monitor_handles(void);
extern int main(void);

void Reset_Handler(void);
void board_fault(void);

static uint32_t semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void board_fault(void)
{
    semihost(SH_WRITE0, "sbms-mcu-selftest: fault (HardFault, MemManage, BusFault or UsageFault)\n");
    semihost(SH_EXIT, (const void *)ADP_RUNTIME_ERROR);
    for (;;) {
    }
}

/* newlib's exit() runs __libc_fini_array, which calls _fini (crti.o's, not linked with
 * -nostartfiles): nothing to do here */
void _init(void);
void _fini(void);
void _init(void)
{
}
void _fini(void)
{
}

void Reset_Handler(void)
{
    uint32_t *src = &__data_load__, *dst = &__data_start__;
    SCB_CPACR |= 0xFu << 20;                       /* CP10, CP11: full access */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    while (dst < &__data_end__) {
        *dst++ = *src++;
    }
    for (dst = &__bss_start__; dst < &__bss_end__; ++dst) {
        *dst = 0u;
    }
    initialise_monitor_handles();
    exit(main());
}

/* the vector table: stack top, reset, NMI, HardFault, MemManage, BusFault, UsageFault */
__attribute__((section(".vectors"), used))
const uintptr_t board_vectors[16] = {
    (uintptr_t)&__stack_top__, (uintptr_t)Reset_Handler, (uintptr_t)board_fault, (uintptr_t)board_fault,
    (uintptr_t)board_fault, (uintptr_t)board_fault, (uintptr_t)board_fault, 0u, 0u, 0u, 0u,
    (uintptr_t)board_fault, (uintptr_t)board_fault, 0u, (uintptr_t)board_fault, (uintptr_t)board_fault,
};

void board_init(void)
{
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0u;                                 /* any write clears it */
    SYST_CSR = 0x5u;                               /* processor clock, enabled, no interrupt */
}

uint32_t board_ticks(void)
{
    return (0x00FFFFFFu - SYST_CVR) & 0x00FFFFFFu;   /* SysTick counts down */
}

void board_spin(uint32_t n)
{
    if (n == 0u) {
        return;
    }
    __asm__ volatile("1:\n\tsubs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
}
