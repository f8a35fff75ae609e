/*
 * board.h - what the self-test (selftest.c) needs from the machine it runs on.
 *
 * board_mps2.c: the MPS2 boards under qemu-system-arm (AN500 Cortex-M7, AN386 Cortex-M4),
 * output through semihosting, a tick counter from SysTick; board_host.c: the host build of
 * the same self-test (the reference results), which counts nothing.
 */
#ifndef SBMS_MCU_BOARD_H
#define SBMS_MCU_BOARD_H

#include <stdint.h>

/** Name of the board ("mps2" or "host"). */
extern const char board_name[];

/** 1 if board_ticks counts anything. */
extern const int board_counts;

/** Bits of the tick counter (24 for SysTick): differences are taken modulo 2^bits. */
extern const int board_tick_bits;

/** Starts the tick counter. */
void board_init(void);

/** The tick counter, counting up (modulo 2^board_tick_bits). */
uint32_t board_ticks(void);

/** Executes exactly 2 n + a few instructions (a two-instruction loop), to calibrate. */
void board_spin(uint32_t n);

#endif /* SBMS_MCU_BOARD_H */
