/*
 * fp_traps.c - floating-point traps with a report (fp_traps.h).
 */
#define _GNU_SOURCE /* feenableexcept, backtrace */
#include "sbms_fp_traps.h"

#include <execinfo.h>
#include <fenv.h>
#include <signal.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char *g_prog = "sbms";

static void put(const char *s)
{
    (void)!write(2, s, strlen(s));
}

static void on_sigfpe(int sig, siginfo_t *info, void *ctx)
{
    const char *what = "unknown";
    char addr[20];
    void *frames[32];
    uintptr_t a = (uintptr_t)info->si_addr;
    int nf, i;
    (void)sig;
    (void)ctx;
    switch (info->si_code) {
    case FPE_FLTINV:
        what = "invalid operation";
        break;
    case FPE_FLTDIV:
        what = "divide by zero";
        break;
    case FPE_FLTOVF:
        what = "overflow";
        break;
    case FPE_INTDIV:
        what = "integer divide by zero";
        break;
    default:
        break;
    }
    /* async-signal-safe output only: write(2) and backtrace_symbols_fd */
    for (i = 15; i >= 0; --i) {
        addr[i] = "0123456789abcdef"[a & 0xFu];
        a >>= 4;
    }
    addr[16] = '\0';
    put(g_prog);
    put(": floating-point exception (");
    put(what);
    put(") at 0x");
    put(addr);
    put("\n");
    nf = backtrace(frames, 32);
    backtrace_symbols_fd(frames, nf, 2);
    abort();
}

int sbms_fp_traps_enable(const char *prog)
{
    struct sigaction sa;
    if (prog != NULL) {
        g_prog = prog;
    }
    memset(&sa, 0, sizeof sa);
    sa.sa_sigaction = on_sigfpe;
    sa.sa_flags = SA_SIGINFO;
    sigemptyset(&sa.sa_mask);
    if (sigaction(SIGFPE, &sa, NULL) != 0) {
        return -1;
    }
    (void)feclearexcept(FE_ALL_EXCEPT);
    return feenableexcept(FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW) == -1 ? -1 : 0;
}
