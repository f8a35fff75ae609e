/**
 * @file sbms_fp_traps.h
 * @brief Floating-point traps for the node and simulator programs (host, glibc): the first invalid
 *        operation (a NaN made), division by zero or overflow raises SIGFPE, and the
 *        handler prints the program's name, the kind, the faulting address and a backtrace
 *        on stderr, then aborts. Map the address to a line with addr2line -e PROGRAM.
 *
 * The exceptions the core and the plant can raise legitimately are none: every division is
 * guarded and non-finite inputs are rejected before arithmetic; sbms-sil runs the whole
 * fault matrix with the traps on.
 *
 * Platform layer (firmware/platform/README.md): glibc's feenableexcept, sigaction and
 * backtrace, once at a node's start-up. Cost: none in the loop (the FPU traps; the handler
 * runs only on a fault and then aborts). Errors: -1 when the handler or the traps cannot
 * be set (the CPU or the C library cannot trap): the caller says so and decides.
 */
#ifndef SBMS_FP_TRAPS_H
#define SBMS_FP_TRAPS_H

/**
 * Installs the SIGFPE handler and enables FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW traps
 * for the calling thread (threads created afterwards inherit them).
 * @param prog  the name printed with the report (a static string)
 * @return 0; -1 if the handler or the traps could not be set.
 */
int sbms_fp_traps_enable(const char *prog);

#endif /* SBMS_FP_TRAPS_H */
