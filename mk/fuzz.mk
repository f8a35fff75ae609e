# mk/fuzz.mk: coverage-guided fuzzing (libFuzzer) of every decoder and parser; the
# targets are tests/fuzz/fuzz_<name>.c, described in docs/design-notes.md ("Fuzzing").
#
#   make fuzz-build                   the fuzz programs, $(FUZZ_BIN)/fuzz_<name>
#   make fuzz [FUZZ_SECONDS=60]       every target for FUZZ_SECONDS s each (parallel with -j)
#   make fuzz-<name> [FUZZ_SECONDS=]  one target (model_json_float: the float build's loader)
#   make fuzz-check [FUZZ_CHECK_SECONDS=10]  (in make check) replays the committed
#                                     regressions and corpora, then fuzzes each target
#                                     for FUZZ_CHECK_SECONDS s
#
# Everything is built with clang (libFuzzer, address and undefined behaviour sanitizers;
# Debian's libclang-rt-14-dev has the runtimes) into its own tree $(FUZZ_DIR): the objects
# of the code under test with -fsanitize=fuzzer-no-link (coverage), the programs with
# -fsanitize=fuzzer (libFuzzer's main). Inputs found while fuzzing go to
# $(FUZZ_DIR)/corpus/<name>/ (the committed seeds in tests/fuzz/corpus/<name>/ are only
# read), crashes to $(FUZZ_DIR)/artifacts/<name>/, logs to $(FUZZ_DIR)/logs/. A finding
# becomes tests/fuzz/regressions/<name>/<file>, replayed by fuzz-check.
# Needs the LCM bindings (lcm_types/lcm.mk) and the app and sim fragments included before.

FUZZ_CC            ?= clang
FUZZ_DIR           := build/fuzz
FUZZ_OBJ           := $(FUZZ_DIR)/obj
FUZZ_BIN           := $(FUZZ_DIR)/bin
FUZZ_SECONDS       ?= 60
FUZZ_CHECK_SECONDS ?= 10

# FUZZ_FAST=1: the build for long runs, in its own tree: the undefined behaviour sanitizer
# only (no AddressSanitizer: every access of the numeric core checked costs ~3x; the fixed
# buffers of the code under test are still bounds-checked by -fsanitize=bounds, part of
# undefined). Findings are replayed on the default build.
ifeq ($(FUZZ_FAST),1)
FUZZ_DIR    := build/fuzz-fast
FUZZ_OBJ    := $(FUZZ_DIR)/obj
FUZZ_BIN    := $(FUZZ_DIR)/bin
FUZZ_SAN    := -fsanitize=undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
else
FUZZ_SAN    := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
endif

# model_json_float: the loader and H*_q check in the float build (libsbms_float,
# sbms-controller-float)
FUZZ_TARGETS := controller plant_node model_json eval_line model_json_float
# targets run by make fuzz but not yet by fuzz-check, because they have an open finding
# (docs/design-notes.md, "Fuzzing"; tests/fuzz/open/): none
FUZZ_OPEN_TARGETS :=
FUZZ_PROGS   := $(FUZZ_TARGETS:%=$(FUZZ_BIN)/fuzz_%) $(FUZZ_OPEN_TARGETS:%=$(FUZZ_BIN)/fuzz_%)

FUZZ_CFLAGS := -std=gnu99 -D_POSIX_C_SOURCE=200809L -O2 -g -Wall -Wextra $(FUZZ_SAN) \
               -fsanitize=fuzzer-no-link -Ifirmware/include -Ifirmware/platform -Itools/host -Ifirmware/app -Isim \
               -I$(LCM_C_DIR)
FUZZ_LDLIBS := $(LCM_LIBS) $(CJSON_LIBS) $(CORE_LDLIBS) $(SODIUM_LIBS)

# the code under test, instrumented: the core, the platform library (model loader), the
# host library (the sbms-eval line handler), the controller and its LCM glue, the plant node, the bindings
FUZZ_SRCS := $(sort $(wildcard firmware/src/*.c)) $(PLATFORM_SRCS) $(HOST_LIB_SRCS) \
             firmware/app/controller.c firmware/app/supervisor.c firmware/app/stream.c firmware/app/goal.c \
             firmware/app/plan.c firmware/app/laws.c firmware/app/controller_io.c firmware/app/goal_auth.c \
             sim/plant.c sim/spatial.c sim/plant_node.c $(LCM_C_SRCS)
FUZZ_OBJS := $(FUZZ_SRCS:%.c=$(FUZZ_OBJ)/%.o)
FUZZ_MAIN_OBJS := $(filter-out %_float.o,$(FUZZ_TARGETS:%=$(FUZZ_OBJ)/tests/fuzz/fuzz_%.o))

# the numeric core (firmware/src, the plant's dynamics) without comparison tracing: its
# comparisons are of loop bounds and of the sanitizers' pointer checks, not of input bytes,
# and tracing them (__sanitizer_cov_trace_cmp8) was 60 % of an input's time; its edges are
# still counted
FUZZ_NUMERIC_SRCS := $(sort $(wildcard firmware/src/*.c)) sim/plant.c sim/spatial.c
$(FUZZ_NUMERIC_SRCS:%.c=$(FUZZ_OBJ)/%.o) $(FUZZ_NUMERIC_SRCS:%.c=$(FUZZ_OBJ)/float/%.o): \
    FUZZ_CFLAGS += -fno-sanitize-coverage=trace-cmp

# lcm-gen's C is not warning-clean (as in lcm_types/lcm.mk, it gets no warning list)
$(LCM_C_SRCS:%.c=$(FUZZ_OBJ)/%.o): FUZZ_CFLAGS += -w
# objects made through the pattern rules below are kept (not intermediate)
.SECONDARY: $(FUZZ_OBJS) $(FUZZ_MAIN_OBJS)

$(FUZZ_OBJ)/%.o: %.c | $(LCM_C_HDRS)
	$(call msg,CC-FUZZ,$@)
	@mkdir -p $(@D)
	$(Q)$(FUZZ_CC) $(FUZZ_CFLAGS) -MMD -MP -c -o $@ $<

# the targets themselves are held to -Werror (nothing else compiles them)
$(FUZZ_OBJ)/tests/fuzz/%.o: tests/fuzz/%.c | $(LCM_C_HDRS)
	$(call msg,CC-FUZZ,$@)
	@mkdir -p $(@D)
	$(Q)$(FUZZ_CC) $(FUZZ_CFLAGS) -Werror -MMD -MP -c -o $@ $<

$(FUZZ_BIN)/fuzz_%: $(FUZZ_OBJ)/tests/fuzz/fuzz_%.o $(FUZZ_OBJS)
	$(call msg,LD-FUZZ,$@)
	@mkdir -p $(@D)
	$(Q)$(FUZZ_CC) $(FUZZ_SAN) -fsanitize=fuzzer -o $@ $^ $(FUZZ_LDLIBS)

# the model loader target in single precision: core and platform library with SBMS_REAL_FLOAT
FUZZ_FLOAT_SRCS := $(sort $(wildcard firmware/src/*.c)) $(PLATFORM_SRCS) tests/fuzz/fuzz_model_json.c
FUZZ_FLOAT_OBJS := $(FUZZ_FLOAT_SRCS:%.c=$(FUZZ_OBJ)/float/%.o)
.SECONDARY: $(FUZZ_FLOAT_OBJS)

$(FUZZ_OBJ)/float/%.o: %.c
	$(call msg,CC-FUZZ,$@)
	@mkdir -p $(@D)
	$(Q)$(FUZZ_CC) $(FUZZ_CFLAGS) -DSBMS_REAL_FLOAT -MMD -MP -c -o $@ $<

$(FUZZ_BIN)/fuzz_model_json_float: $(FUZZ_FLOAT_OBJS)
	$(call msg,LD-FUZZ,$@)
	@mkdir -p $(@D)
	$(Q)$(FUZZ_CC) $(FUZZ_SAN) -fsanitize=fuzzer -o $@ $^ $(CJSON_LIBS) $(CORE_LDLIBS)

FUZZ_ALL_TARGETS := $(FUZZ_TARGETS) $(FUZZ_OPEN_TARGETS)

.PHONY: fuzz fuzz-build fuzz-check $(FUZZ_ALL_TARGETS:%=fuzz-%) $(FUZZ_TARGETS:%=fuzz-check-%)

fuzz-build: $(FUZZ_PROGS)

fuzz: $(FUZZ_ALL_TARGETS:%=fuzz-%)

$(FUZZ_ALL_TARGETS:%=fuzz-%): fuzz-%: $(FUZZ_BIN)/fuzz_%
	$(Q)bash mk/fuzz-run.sh run $* $(FUZZ_SECONDS) $(FUZZ_DIR)

fuzz-check: $(FUZZ_TARGETS:%=fuzz-check-%)

$(FUZZ_TARGETS:%=fuzz-check-%): fuzz-check-%: $(FUZZ_BIN)/fuzz_%
	$(Q)bash mk/fuzz-run.sh check $* $(FUZZ_CHECK_SECONDS) $(FUZZ_DIR)

ALL_OBJS += $(FUZZ_OBJS) $(FUZZ_MAIN_OBJS) $(FUZZ_FLOAT_OBJS)
