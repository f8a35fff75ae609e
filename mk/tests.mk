# mk/tests.mk: CMocka test programs and the `check` / `test` targets.
#
# Every tests/test_<unit>.c is one program, $(TST)/test_<unit>, built with the sanitizers
# and linked with: its own object, $(TEST_EXTRA_test_<unit>) (extra objects or libraries,
# e.g. TEST_EXTRA_test_plant := $(TOBJ)/sim/plant.o), the shared helpers tests/support/*.c,
# the host and platform libraries, the core, CMocka, cJSON, libm, and $(TEST_LDLIBS_test_<unit>).
# Programs run from the repository root with $(TEST_ENV) (VAR=value words, no spaces in
# values) in their environment; add to TEST_RUN_DEPS whatever they need at run time.

TESTS     := $(patsubst tests/%.c,%,$(sort $(wildcard tests/test_*.c)))
TEST_BINS := $(TESTS:%=$(TST)/%)

TEST_SUPPORT_SRCS := $(sort $(wildcard tests/support/*.c))
TEST_SUPPORT_OBJS := $(TEST_SUPPORT_SRCS:%.c=$(TOBJ)/%.o)
TEST_LDLIBS       := $(CMOCKA_LIBS) $(CJSON_LIBS) $(SODIUM_LIBS) $(CORE_LDLIBS)

# sbms-eval built with the sanitizers, driven by tests/test_sbms_eval.c
TEST_SBMS_EVAL := $(TST)/sbms-eval

TEST_RUN_DEPS += $(TEST_SBMS_EVAL)
TEST_ENV      += SBMS_EVAL=$(abspath $(TEST_SBMS_EVAL)) UBSAN_OPTIONS=print_stacktrace=1

$(eval $(call compile-rules,tests,HOST_CFLAGS))

# tests/shim/lcm_fail.c: LD_PRELOAD fault injection into the LCM calls of a running node
# (tools/tests/test_node_lcm_failures.py). Built without the sanitizers and without the
# user CFLAGS (so without --coverage in make coverage): it is preloaded into the plain
# nodes of $(BIN), and it is a test tool, not measured code.
TEST_LCM_FAIL := $(LIB)/liblcm_fail.so
TEST_RUN_DEPS += $(TEST_LCM_FAIL)
$(TEST_LCM_FAIL): tests/shim/lcm_fail.c
	$(call msg,CCSO,$@)
	@mkdir -p $(@D)
	$(Q)$(CC) -std=c99 -Wall -Wextra -Werror -O2 -fPIC -shared -o $@ $< -ldl

# tests/test_controller_alloc.c counts the heap calls of everything linked statically into
# it through the linker's --wrap: its __wrap_<f> counts and calls __real_<f> (the C
# library's), with or without the sanitizers and on every target
TEST_ALLOC_WRAPPED := malloc calloc realloc free posix_memalign aligned_alloc strdup strndup
TEST_LDLIBS_test_controller_alloc += $(TEST_ALLOC_WRAPPED:%=-Wl,--wrap=%)
# tests/test_controller.c checks the controller's torque in the plant's independent
# dynamics; tests/test_jac.c takes the zero-momentum base twist from the plant
TEST_EXTRA_test_controller += $(TEST_SIM_LIB)
TEST_EXTRA_test_jac        += $(TEST_SIM_LIB)
$(TOBJ)/tests/test_jac.o: HOST_CFLAGS += -Isim
# tests/test_task.c and tests/test_rac.c fly the task-space laws on the plant
TEST_EXTRA_test_task       += $(TEST_SIM_LIB)
TEST_EXTRA_test_rac        += $(TEST_SIM_LIB)
$(TOBJ)/tests/test_task.o $(TOBJ)/tests/test_rac.o: HOST_CFLAGS += -Isim

.SECONDEXPANSION:
$(TEST_BINS): $(TST)/%: $(TOBJ)/tests/%.o $$(TEST_EXTRA_$$*) $(TEST_SUPPORT_OBJS) \
                        $(TEST_HOST_LIB) $(TEST_PLATFORM_LIB) $(TEST_CORE_LIB)
	$(call link,$(SAN_FLAGS),$(TEST_LDLIBS_$*) $(TEST_LDLIBS))

$(TEST_SBMS_EVAL): $(TOBJ)/tools/host/sbms_eval.o $(TEST_HOST_LIB) $(TEST_PLATFORM_LIB) $(TEST_CORE_LIB)
	$(call link,$(SAN_FLAGS),$(HOST_LDLIBS))

ALL_OBJS += $(TESTS:%=$(TOBJ)/tests/%.o) $(TEST_SUPPORT_OBJS) $(TOBJ)/tools/host/sbms_eval.o

# Python tests of tools/, run with the project venv's $(PYTHON) (mk/deps.mk)
PYTEST_DIR := tools/tests

.PHONY: check test tests

# the test programs only, without running them
tests: $(TEST_BINS) $(TEST_RUN_DEPS)

# build and run everything, assuming `make deps` has been done: the fuzz targets first
# (replay of the committed inputs and a short run each, mk/fuzz.mk; -k: a failing one does
# not stop the rest), then the test programs and pytest; one summary counts all three
check: all tests
	$(Q)rm -rf $(FUZZ_DIR)/status
	$(Q)$(MAKE) --no-print-directory -k fuzz-check || true
	$(Q)bash mk/run-tests.sh --env '$(TEST_ENV)' --pytest '$(PYTHON)' '$(PYTEST_DIR)' \
	    --fuzz '$(FUZZ_DIR)/status' '$(FUZZ_TARGETS)' -- $(TEST_BINS)

# what CI runs: deps first (in its own make, so that nothing compiles before the
# packages are there), then the whole suite
test: deps
	$(Q)$(MAKE) --no-print-directory check
