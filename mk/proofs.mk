# mk/proofs.mk: `make proofs`, machine-checked properties of the firmware core
# (firmware/src/*.c), each failing the build when it stops holding. `make check` (and so
# `make test`) runs them too.
#
#   proof-strict    the core compiles with the strict C99 warning list and -Werror on gcc
#                   and clang, in double and in float (-DSBMS_REAL_FLOAT)
#   proof-heap      nm on those objects: no allocation function anywhere, and nothing
#                   undefined beyond tests/proofs/allowed_undefined.txt (libm + mem*)
#   proof-stack     no VLA or alloca (every frame static), no indirect call, no recursion
#                   (the call graph from gcc -fcallgraph-info=su is acyclic), and the
#                   worst-case stack of every public sbms_* function within PROOF_STACK_BOUND
#   proof-cppcheck  cppcheck clean on firmware/src, double and float
#   proof-sanitize  the core's CMocka programs are built with ASan and UBSan, UB fatal
#   proof-includes  the include directions of the layers (tests/proofs/check_includes.py):
#                   every #include of firmware/ and sim/ goes down (core and its headers <
#                   firmware/platform < firmware/app < sim < tools), libraries only where
#                   allowed; the -I flags each layer is compiled with are checked too
#   proof-fnlen     no function of the controller (firmware/app: controller.c and its parts)
#                   longer than 80 lines (tests/proofs/check_fn_length.py)
#
# Also here (end of file): the float build of the core and tests/test_float.c, which
# mk/tests.mk runs with the other CMocka programs.
#
# Objects go to $(PROOF_DIR)/<compiler>-<precision>/, reports to $(PROOF_DIR)/*.txt.
# Needs mk/config.mk, mk/core.mk and mk/tests.mk included before it.

PYTHON3 ?= /usr/bin/python3
PROOF_GCC   ?= gcc
PROOF_CLANG ?= clang
CPPCHECK    ?= cppcheck
PROOF_DIR   := $(BUILD_DIR)/proofs

# the strict list itself, spelled out here rather than taken from CORE_CFLAGS, so that
# loosening the everyday flags cannot loosen the proof
PROOF_STRICT := -std=c99 -pedantic -Wall -Wextra -Wconversion -Wdouble-promotion -Wshadow \
                -Wvla -Wcast-qual -Wstrict-prototypes -Werror
PROOF_CFLAGS := $(PROOF_STRICT) -Wmissing-prototypes -O2 -Ifirmware/include

PROOF_COMPILERS  := gcc clang
PROOF_PRECISIONS := double float
PROOF_CC_gcc     := $(PROOF_GCC)
PROOF_CC_clang   := $(PROOF_CLANG)
PROOF_DEF_double :=
PROOF_DEF_float  := -DSBMS_REAL_FLOAT

# gcc also writes the call graph with frame sizes (.ci) and the stack-usage list (.su).
# Two x86 details would make the sizes lie: gcc pushes some outgoing arguments and then
# calls the frame "dynamic,bounded" (-maccumulate-outgoing-args reserves them in the
# frame instead, so every frame of a correct core is "static" and anything else, alloca or
# a VLA, fails proof-stack), and leaf functions use the 128-byte red zone below the stack
# pointer, which the frame size leaves out (-mno-red-zone counts it in).
PROOF_X86 = $(filter x86_64% i%86%,$(shell $(PROOF_GCC) -dumpmachine))
PROOF_EXTRA_gcc    = -fcallgraph-info=su -fstack-usage \
                     $(if $(PROOF_X86),-maccumulate-outgoing-args -mno-red-zone)
PROOF_EXTRA_clang :=

# worst-case stack per public function, bytes, for the configured SBMS_MAX_DOF (12)
PROOF_STACK_BOUND ?= 4096
# what a call into libm (or mem*) is charged: the leaf routines are not in the graph
PROOF_EXTERN_FRAME ?= 256
PROOF_ALLOW := tests/proofs/allowed_undefined.txt

# $(call proof-config,COMPILER,PRECISION): objects and their pattern rule
define proof-config
PROOF_OBJS_$(1)_$(2) := $$(CORE_SRCS:firmware/src/%.c=$$(PROOF_DIR)/$(1)-$(2)/%.o)
$$(PROOF_DIR)/$(1)-$(2)/%.o: firmware/src/%.c mk/proofs.mk
	$$(call msg,CC,$$@)
	@mkdir -p $$(@D)
	$$(Q)$$(PROOF_CC_$(1)) $$(PROOF_CFLAGS) $$(PROOF_DEF_$(2)) $$(PROOF_EXTRA_$(1)) -MMD -MP -c -o $$@ $$<
ALL_OBJS += $$(PROOF_OBJS_$(1)_$(2))
endef
$(foreach c,$(PROOF_COMPILERS),$(foreach p,$(PROOF_PRECISIONS),$(eval $(call proof-config,$(c),$(p)))))

PROOF_ALL_OBJS := $(foreach c,$(PROOF_COMPILERS),$(foreach p,$(PROOF_PRECISIONS),$(PROOF_OBJS_$(c)_$(p))))

# the core's own CMocka programs (not the app's or the plant's)
PROOF_SAN_TESTS := $(filter $(addprefix $(TST)/,test_la test_model test_kin test_dyn test_jac test_manip test_float),$(TEST_BINS))

.PHONY: proofs proof-strict proof-heap proof-stack proof-cppcheck proof-sanitize proof-includes proof-fnlen

proofs: proof-strict proof-heap proof-stack proof-cppcheck proof-sanitize proof-includes proof-fnlen
	@echo 'proofs: all passed (strict C99 gcc+clang double+float, no heap, no VLA/recursion, stack bound, cppcheck, sanitizers, include directions, function lengths)'

# the controller's sources (controller.c and the files of controller_internal.h)
PROOF_FNLEN_SRCS := firmware/app/controller.c firmware/app/supervisor.c firmware/app/stream.c \
                    firmware/app/goal.c firmware/app/plan.c firmware/app/laws.c
proof-fnlen: tests/proofs/check_fn_length.py $(PROOF_FNLEN_SRCS)
	$(Q)$(PYTHON3) tests/proofs/check_fn_length.py --max 80 $(PROOF_FNLEN_SRCS)

# the flags every layer is compiled with, so that an -I into a layer above fails too
proof-includes: tests/proofs/check_includes.py
	$(Q)$(PYTHON3) tests/proofs/check_includes.py --gen-dir $(LCM_C_DIR) \
	    --cflags 'firmware/src=$(CORE_CFLAGS)' --cflags 'firmware/include=$(CORE_CFLAGS)' \
	    --cflags 'firmware/platform=$(PLATFORM_CFLAGS)' --cflags 'firmware/app=$(APP_CFLAGS)' \
	    --cflags 'sim=$(SIM_CFLAGS)' --cflags 'sim=$(HARNESS_CFLAGS)'

# compiling every object is the proof
proof-strict: $(PROOF_ALL_OBJS)
	@echo 'proof-strict: $(words $(CORE_SRCS)) core sources clean with $(PROOF_STRICT) on $(PROOF_COMPILERS), $(PROOF_PRECISIONS)'

proof-heap: $(PROOF_ALL_OBJS) tests/proofs/check_symbols.py $(PROOF_ALLOW)
	$(Q)$(foreach c,$(PROOF_COMPILERS),$(foreach p,$(PROOF_PRECISIONS), \
	    $(PYTHON3) tests/proofs/check_symbols.py --allow $(PROOF_ALLOW) --label 'proof-heap $(c)-$(p)' \
	        $(PROOF_OBJS_$(c)_$(p)) &&)) true

# the graph of the gcc objects, one report per precision
proof-stack: $(PROOF_OBJS_gcc_double) $(PROOF_OBJS_gcc_float) tests/proofs/stack_check.py
	$(Q)for p in $(PROOF_PRECISIONS); do \
	    $(PYTHON3) tests/proofs/stack_check.py --bound $(PROOF_STACK_BOUND) \
	        --extern-file $(PROOF_ALLOW) --extern-frame $(PROOF_EXTERN_FRAME) \
	        --title "worst-case stack, host gcc -O2, $$p, SBMS_MAX_DOF=12 (bytes)" \
	        $(PROOF_DIR)/gcc-$$p/*.ci > $(PROOF_DIR)/stack-$$p.txt \
	        || { cat $(PROOF_DIR)/stack-$$p.txt; exit 1; }; \
	    cat $(PROOF_DIR)/stack-$$p.txt; \
	done

# Checks: warning, style, performance, portability (not "information", which is only
# about include paths, nor "unusedFunction", which cannot see the callers of a library).
# One explicit configuration per precision: without -D/-U cppcheck mixes the float and
# double configurations in its whole-program pass and reports float[3] buffers read as
# double[3] (a false ctuArrayIndex). tests/proofs/cppcheck-suppressions.xml lists and
# justifies each suppression.
PROOF_CPPCHECK_FLAGS := --enable=warning,style,performance,portability --std=c99 \
                        --error-exitcode=1 --inline-suppr -q \
                        --suppress-xml=tests/proofs/cppcheck-suppressions.xml -Ifirmware/include

proof-cppcheck: $(CORE_SRCS) tests/proofs/cppcheck-suppressions.xml
	$(call msg,CPPCHK,firmware/src)
	$(Q)$(CPPCHECK) $(PROOF_CPPCHECK_FLAGS) -USBMS_REAL_FLOAT firmware/src
	$(Q)$(CPPCHECK) $(PROOF_CPPCHECK_FLAGS) -DSBMS_REAL_FLOAT firmware/src
	@echo 'proof-cppcheck: firmware/src clean (double and float)'

# ASan's and UBSan's run-time entry points are in every core test program, and UBSan's
# are the _abort forms that -fno-sanitize-recover=all selects (UB ends the test).
proof-sanitize: $(PROOF_SAN_TESTS)
ifeq ($(findstring address,$(SANITIZE))$(findstring undefined,$(SANITIZE)),addressundefined)
	$(Q)for t in $(PROOF_SAN_TESTS); do \
	    syms=$$(nm $$t) || exit 1; \
	    echo "$$syms" | grep -q '__asan_init' \
	        || { echo "proof-sanitize: FAIL: $$t is not built with ASan" >&2; exit 1; }; \
	    echo "$$syms" | grep -q '__ubsan_handle_.*_abort' \
	        || { echo "proof-sanitize: FAIL: $$t is not built with fatal UBSan" >&2; exit 1; }; \
	done
	@echo 'proof-sanitize: $(notdir $(PROOF_SAN_TESTS)) built with -fsanitize=$(SANITIZE) -fno-sanitize-recover=all'
else
	@echo 'proof-sanitize: skipped (SANITIZE=$(SANITIZE), not address,undefined)'
endif

# `make check` runs the proofs too
check: proofs

# --- single precision: tests/test_float.c ------------------------------------------------
# The float build of the core and of the model loader (sanitized, like every library a
# test links), libsbms_float.a. test_float is compiled with -DSBMS_REAL_FLOAT and gets this
# library first on its link line, so every sbms_* symbol it uses comes from the float
# build; the double libraries that mk/tests.mk appends then contribute nothing (the test
# also checks that the library's model layout is the float one).
FLOAT_TOBJ      := $(TST)/float/obj
FLOAT_LIB_OBJS  := $(CORE_SRCS:%.c=$(FLOAT_TOBJ)/%.o) $(PLATFORM_SRCS:%.c=$(FLOAT_TOBJ)/%.o)
FLOAT_LIB       := $(TST)/float/lib/libsbms_float.a

$(FLOAT_TOBJ)/firmware/src/%.o: firmware/src/%.c
	$(call compile,$(CORE_CFLAGS) -DSBMS_REAL_FLOAT $(SAN_FLAGS) -g)
$(FLOAT_TOBJ)/firmware/platform/%.o: firmware/platform/%.c
	$(call compile,$(PLATFORM_CFLAGS) -DSBMS_REAL_FLOAT $(SAN_FLAGS) -g)

$(FLOAT_LIB): $(FLOAT_LIB_OBJS)
	$(archive)

# The double reference: float-ref runs the double core on FLOAT_REF_COUNT random states
# of each model and writes FLOAT_REF_DATA, which test_float reads (path compiled in).
# TARGET_RUN runs a program of the build's target (qemu under `make test-cross`).
TARGET_RUN      ?=
FLOAT_REF_BIN   := $(TST)/float-ref
FLOAT_REF_DATA  := $(TST)/float_ref.txt
FLOAT_REF_COUNT ?= 2000
FLOAT_REF_SEED  := 20240601
FLOAT_MODELS    := table1 arm7 skew3 onelink twolink

$(FLOAT_REF_BIN): $(TOBJ)/tests/proofs/float_ref.o $(TEST_PLATFORM_LIB) $(TEST_CORE_LIB)
	$(call link,$(SAN_FLAGS),$(PLATFORM_LDLIBS))

$(FLOAT_REF_DATA): $(FLOAT_REF_BIN) $(FLOAT_MODELS:%=models/%.json)
	$(call msg,RUN,$@)
	$(Q)$(TARGET_RUN) $(FLOAT_REF_BIN) $@ $(FLOAT_REF_COUNT) $(FLOAT_REF_SEED) $(FLOAT_MODELS:%=models/%.json)

$(TOBJ)/tests/test_float.o: HOST_CFLAGS += -DSBMS_REAL_FLOAT -DSBMS_FLOAT_REF_DEFAULT='"$(FLOAT_REF_DATA)"'
TEST_EXTRA_test_float := $(FLOAT_LIB)
TEST_RUN_DEPS         += $(FLOAT_REF_DATA)
# tests.mk expanded TEST_RUN_DEPS in its rule before this fragment: name the data here too
tests: $(FLOAT_REF_DATA)
TEST_RUN_DEPS_CROSS   += $(FLOAT_REF_DATA)

ALL_OBJS += $(FLOAT_LIB_OBJS) $(TOBJ)/tests/proofs/float_ref.o

# --- single precision: tests/test_float_task.c -------------------------------------------
# The task space and the resolved-acceleration law in float against the double core:
# float-task-ref writes FLOAT_TASK_REF_COUNT random states, base poses and references of
# table1 and arm7 with the double results; test_float_task (float, like test_float) reads it.
FLOAT_TASK_REF_BIN   := $(TST)/float-task-ref
FLOAT_TASK_REF_DATA  := $(TST)/float_task_ref.txt
FLOAT_TASK_REF_COUNT ?= 500
FLOAT_TASK_REF_SEED  := 20261215
FLOAT_TASK_MODELS    := table1 arm7

$(FLOAT_TASK_REF_BIN): $(TOBJ)/tests/proofs/float_task_ref.o $(TEST_PLATFORM_LIB) $(TEST_CORE_LIB)
	$(call link,$(SAN_FLAGS),$(PLATFORM_LDLIBS))

$(FLOAT_TASK_REF_DATA): $(FLOAT_TASK_REF_BIN) $(FLOAT_TASK_MODELS:%=models/%.json)
	$(call msg,RUN,$@)
	$(Q)$(TARGET_RUN) $(FLOAT_TASK_REF_BIN) $@ $(FLOAT_TASK_REF_COUNT) $(FLOAT_TASK_REF_SEED) $(FLOAT_TASK_MODELS:%=models/%.json)

$(TOBJ)/tests/test_float_task.o: HOST_CFLAGS += -DSBMS_REAL_FLOAT -DSBMS_FLOAT_TASK_REF_DEFAULT='"$(FLOAT_TASK_REF_DATA)"'
TEST_EXTRA_test_float_task := $(FLOAT_LIB)
TEST_RUN_DEPS              += $(FLOAT_TASK_REF_DATA)
tests: $(FLOAT_TASK_REF_DATA)
TEST_RUN_DEPS_CROSS        += $(FLOAT_TASK_REF_DATA)

ALL_OBJS += $(TOBJ)/tests/proofs/float_task_ref.o
