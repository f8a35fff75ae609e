/*
 * board_host.c - the host side of the self-test (board.h): no counter, no calibration loop.
 */
#include "board.h"

const char board_name[] = "host";
const int board_counts = 0;
const int board_tick_bits = 32;

void board_init(void)
{
}

uint32_t board_ticks(void)
{
    return 0u;
}

void board_spin(uint32_t n)
{
    (void)n;
}
