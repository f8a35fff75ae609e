/*
 * test_controller_alloc.c - the controller's steady-state loop makes no heap allocation.
 *
 * Runs the lockstep exchange of the SIL (plant state encoded to bytes, decoded, one
 * controller cycle with its command and telemetry encoded into the static buffers, the
 * command decoded by the plant) and counts heap calls after a warm-up, two ways:
 *
 *   - always: the linker's --wrap of malloc, calloc, realloc, free, posix_memalign,
 *     aligned_alloc, strdup and strndup (mk/tests.mk). Every call of these from code
 *     linked statically into this program (the core, the controller and its I/O, the
 *     plant node, the LCM type bindings, this file) lands in a __wrap_ function below,
 *     which counts it and calls the C library's. Works with or without the sanitizers and
 *     on any target (the aarch64 suite under qemu runs it too).
 *   - when built with the sanitizers: also the sanitizer allocator's hooks, which see
 *     every allocation of the whole process (the C library's own included).
 *
 * Both counts must be zero. The transport itself (lcm_publish / lcm_handle, inside liblcm)
 * is outside this loop and outside the count.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "controller.h"
#include "controller_io.h"
#include "plant_node.h"
#include "support/fixtures.h"

/* the sanitizer runtime's hook API (sanitizer/allocator_interface.h); weak, so that a build
 * without sanitizers links and counts through the wrappers alone */
extern int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void *, size_t),
                                                     void (*free_hook)(const volatile void *))
    __attribute__((weak));

static volatile int counting;
static volatile long wrap_allocations;   /* through the __wrap_ functions */
static volatile long wrap_frees;
static volatile long hook_allocations;   /* through the sanitizer hooks */
static volatile long hook_frees;

/* --- the linker's --wrap: the C library's functions are __real_*; declared here -------- */
void *__real_malloc(size_t size);
void *__real_calloc(size_t count, size_t size);
void *__real_realloc(void *p, size_t size);
void __real_free(void *p);
int __real_posix_memalign(void **p, size_t alignment, size_t size);
void *__real_aligned_alloc(size_t alignment, size_t size);
char *__real_strdup(const char *s);
char *__real_strndup(const char *s, size_t n);

void *__wrap_malloc(size_t size);
void *__wrap_calloc(size_t count, size_t size);
void *__wrap_realloc(void *p, size_t size);
void __wrap_free(void *p);
int __wrap_posix_memalign(void **p, size_t alignment, size_t size);
void *__wrap_aligned_alloc(size_t alignment, size_t size);
char *__wrap_strdup(const char *s);
char *__wrap_strndup(const char *s, size_t n);

static void note_allocation(void)
{
    if (counting) {
        wrap_allocations++;
    }
}

void *__wrap_malloc(size_t size)
{
    note_allocation();
    return __real_malloc(size);
}

void *__wrap_calloc(size_t count, size_t size)
{
    note_allocation();
    return __real_calloc(count, size);
}

void *__wrap_realloc(void *p, size_t size)
{
    note_allocation();
    return __real_realloc(p, size);
}

void __wrap_free(void *p)
{
    if (counting && p != NULL) {
        wrap_frees++;
    }
    __real_free(p);
}

int __wrap_posix_memalign(void **p, size_t alignment, size_t size)
{
    note_allocation();
    return __real_posix_memalign(p, alignment, size);
}

void *__wrap_aligned_alloc(size_t alignment, size_t size)
{
    note_allocation();
    return __real_aligned_alloc(alignment, size);
}

char *__wrap_strdup(const char *s)
{
    note_allocation();
    return __real_strdup(s);
}

char *__wrap_strndup(const char *s, size_t n)
{
    note_allocation();
    return __real_strndup(s, n);
}

/* --- the sanitizer hooks ---------------------------------------------------------------- */
static void on_malloc(const volatile void *p, size_t size)
{
    (void)p;
    (void)size;
    if (counting) {
        hook_allocations++;
    }
}

static void on_free(const volatile void *p)
{
    (void)p;
    if (counting) {
        hook_frees++;
    }
}

/* a pointer the compiler cannot prove unused, so that the probe's malloc/free stay */
static void *volatile probe;

/* one known allocation and free while counting: both counters must see exactly it, so
 * that a counter that is not connected (no --wrap, no hooks) cannot pass the test */
static void check_counters_see_one_allocation(int have_hooks)
{
    wrap_allocations = wrap_frees = hook_allocations = hook_frees = 0;
    counting = 1;
    probe = malloc(24);
    free(probe);
    counting = 0;
    probe = NULL;
    assert_int_equal(wrap_allocations, 1);
    assert_int_equal(wrap_frees, 1);
    if (have_hooks) {
        assert_int_equal(hook_allocations, 1);
        assert_int_equal(hook_frees, 1);
    }
    wrap_allocations = wrap_frees = hook_allocations = hook_frees = 0;
}

/* Verifies: SBMS-NODE-006, SBMS-CORE-002 */
static void test_controller_loop_makes_no_allocation_after_start(void **state)
{
    static sbms_model_t model;
    static sbms_controller_t ctl;
    static sbms_ctlio_t io;
    static sbms_plant_node_t node;
    static sbms_state_t st;
    static sbms_command_t cmd;
    static const double goal_q[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
    sbms_ctrl_gains_t gains;
    sbms_controller_goal_t goal;
    sbms_plant_node_config_t pcfg;
    sbms_plant_state_t x0;
    const int have_hooks = __sanitizer_install_malloc_and_free_hooks != NULL;
    int k, j, exchanges = 0;
    (void)state;

    /* start-up: everything that may allocate happens here */
    fx_load_model("table1", &model);
    assert_int_equal(sbms_ctrl_gains_default(&gains, &model, 20.0, 20.0), SBMS_OK);
    assert_int_equal(sbms_controller_init(&ctl, &model, &gains, NULL), SBMS_OK);
    assert_int_equal(sbms_controller_self_test(&ctl), SBMS_OK);
    memset(&goal, 0, sizeof goal);
    goal.n = 6;
    for (j = 0; j < 6; ++j) {
        goal.q_goal_rad[j] = goal_q[j];
    }
    goal.duration_s = 4.0; /* no saturation at table1's 20 N m */
    assert_int_equal(sbms_controller_set_goal(&ctl, &goal), SBMS_OK);
    sbms_plant_node_config_default(&pcfg);
    pcfg.mode = SBMS_PLANT_NODE_LOCKSTEP;
    pcfg.dt_s = 1e-3;
    pcfg.duration_s = 5.0;
    sbms_plant_state_rest(&x0);
    assert_int_equal(sbms_plant_node_init(&node, &model, &pcfg, &x0, NULL), 0);
    assert_int_equal(sbms_ctlio_init(&io, &ctl, NULL, ""), 0);
    if (have_hooks) {
        assert_int_equal(__sanitizer_install_malloc_and_free_hooks(on_malloc, on_free), 1);
    }
    check_counters_see_one_allocation(have_hooks);

    /* the loop: warm-up, then count over tracking and hold */
    for (k = 0; !sbms_plant_node_done(&node); ++k) {
        counting = (k >= 20);
        assert_int_equal(sbms_plant_node_make_state(&node, 0, NULL), 0);
        assert_true(sbms_state_t_decode(node.buf, 0, node.buf_len, &st) >= 0);
        sbms_ctlio_take_state(&io, &st, st.utime);
        assert_int_equal(sbms_ctlio_cycle(&io, st.utime, 0u, 0.0), 0);
        assert_true(sbms_command_t_decode(io.cmd_buf, 0, io.cmd_len, &cmd) >= 0);
        (void)sbms_plant_node_handle_command(&node, &cmd, 0.0);
        assert_int_equal(sbms_plant_node_advance(&node), 0);
        exchanges++;
    }
    counting = 0;

    print_message("heap calls in %d exchanges after the warm-up: %ld allocations, %ld frees (--wrap)",
                  exchanges - 20, wrap_allocations, wrap_frees);
    if (have_hooks) {
        print_message("; %ld allocations, %ld frees (sanitizer hooks)", hook_allocations, hook_frees);
    }
    print_message("\n");
    assert_int_equal(wrap_allocations, 0);
    assert_int_equal(wrap_frees, 0);
    assert_int_equal(hook_allocations, 0);
    assert_int_equal(hook_frees, 0);
    /* the loop really flew the motion: ended in HOLD at the goal */
    assert_true(exchanges >= 4900);
    assert_int_equal(ctl.mode, SBMS_CONTROLLER_HOLD);
    for (j = 0; j < 6; ++j) {
        fx_assert_close(st.q[j], goal_q[j], 0.0, 1e-5, "final q", j);
    }
    sbms_plant_node_close(&node);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_controller_loop_makes_no_allocation_after_start),
    };
    return cmocka_run_group_tests_name("controller_alloc", tests, NULL, NULL);
}
