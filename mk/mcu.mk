# mk/mcu.mk: the core as static libraries for bare-metal Cortex-M, with a size and stack
# report and a link test.
#
#   make mcu   build/mcu/<mcu>-<opt>/lib/libsbms.a for
#                m7   Cortex-M7, double-precision FPU, double (the default sbms_real)
#                m4f  Cortex-M4F, single-precision FPU, float (-DSBMS_REAL_FLOAT)
#              at -O2 and -Os; then per build: the allow-list check of the objects' undefined
#              symbols (as proof-heap), the link test bin/mcu-link.elf (a main calling
#              sbms_dyn_eval and sbms_ctrl_step on the compiled-in table1 model, linked
#              with newlib-nano and nosys) checked to hold no malloc, and finally
#              build/mcu/report.md (sizes per module, worst-case stack per public
#              function), which is also printed. Each build also links
#              bin/mcu-selftest.elf (tests/mcu/: selftest.c on the MPS2 start-up code and
#              memory map, semihosting through newlib's librdimon) for qemu-system-arm.
#   make mcu-qemu  runs every self-test under qemu-system-arm (M7: -M mps2-an500, M4F:
#              -M mps2-an386, -icount shift=0) beside the host build of the same self-test
#              (bin/sbms-mcu-selftest, -float): instructions per sbms_dyn_eval and per
#              sbms_ctrl_step, and the differences from the host's results, into
#              build/mcu/qemu.json and qemu.md (python3 -m sbms_tools.mcu_qemu).
#              tools/tests/test_mcu_qemu.py checks the same in `make test`.
#
#   MCU_CROSS_COMPILE  toolchain prefix (default arm-none-eabi-)
#
# Each build is this makefile again (as mk/README.md describes for another platform) with
# BUILD_DIR=build/mcu/<mcu>-<opt>, the MCU's flags in CFLAGS (appended last, so -Os wins
# over the core's -O2) and the goal mcu-inner. The core's own rules and flags build it.

MCU_DIR           := build/mcu
MCU_CROSS_COMPILE ?= arm-none-eabi-
MCU_NAMES         := m7 m4f
MCU_OPTS          := O2 Os
MCU_ARCH_m7       := -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb
MCU_ARCH_m4f      := -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb -DSBMS_REAL_FLOAT
# sections per function for --gc-sections; the call graph and frames for the stack report
MCU_CFLAGS        := -ffunction-sections -fdata-sections -fcallgraph-info=su -fstack-usage
MCU_LINK_FLAGS    := --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections
MCU_BUILDS        := $(foreach m,$(MCU_NAMES),$(foreach o,$(MCU_OPTS),$(m)-$(o)))
MCU_REPORT        := $(MCU_DIR)/report.md
comma             := ,

.PHONY: mcu mcu-inner $(MCU_BUILDS:%=mcu-%)

mcu: $(MCU_BUILDS:%=mcu-%)
	$(Q)$(PYTHON3) tests/proofs/mcu_report.py --size $(MCU_CROSS_COMPILE)size --cc $(MCU_CROSS_COMPILE)gcc \
	    --bound $(PROOF_STACK_BOUND) --extern-file $(PROOF_ALLOW) --extern-frame $(PROOF_EXTERN_FRAME) \
	    $(foreach b,$(MCU_BUILDS),'$(b)=$(MCU_DIR)/$(b)') \
	    $(foreach m,$(MCU_NAMES),'--flags=$(m)-O2$(comma) $(m)-Os=$(MCU_ARCH_$(m)) -O2 or -Os $(MCU_CFLAGS)') -o $(MCU_REPORT)
	@echo 'mcu: $(MCU_REPORT)'

# one inner make per MCU and optimization level
$(MCU_BUILDS:%=mcu-%): mcu-%:
	+$(Q)$(MAKE) --no-print-directory BUILD_DIR=$(MCU_DIR)/$* CROSS_COMPILE=$(MCU_CROSS_COMPILE) \
	    SANITIZE= CFLAGS='$(MCU_ARCH_$(firstword $(subst -, ,$*))) -$(lastword $(subst -, ,$*)) $(MCU_CFLAGS) $(CFLAGS)' \
	    mcu-inner

# --- the inner make (BUILD_DIR = build/mcu/<mcu>-<opt>) ----------------------------------
MCU_MODEL_C   := $(BUILD_DIR)/gen/mcu_model.c
MCU_LINK_OBJS := $(OBJ)/mcu/mcu_main.o $(OBJ)/mcu/mcu_model.o
MCU_ELF       := $(BIN)/mcu-link.elf

# the compiled-in model, generated from models/table1.json by the model tool
$(MCU_MODEL_C): models/table1.json $(MODEL_C_TOOL)
	$(call msg,GEN,$@)
	@mkdir -p $(@D)
	$(Q)$(MODEL_C) $< -o $@ --name sbms_mcu_model

# the link test is compiled like the core (strict flags)
$(OBJ)/mcu/mcu_main.o: tests/proofs/mcu_main.c
	$(call compile,$(CORE_CFLAGS))
$(OBJ)/mcu/mcu_model.o: $(MCU_MODEL_C)
	$(call compile,$(CORE_CFLAGS))

$(MCU_ELF): $(MCU_LINK_OBJS) $(CORE_LIB)
	$(call link,$(CFLAGS) $(MCU_LINK_FLAGS) -Wl$(comma)-Map=$(@:.elf=.map),$(CORE_LDLIBS))

# the self-test for qemu-system-arm (tests/mcu/: selftest.c on the MPS2 board support,
# semihosting output through newlib's librdimon, linked with the board's memory map)
MCU_SELFTEST_ELF  := $(BIN)/mcu-selftest.elf
MCU_SELFTEST_OBJS := $(OBJ)/mcu/selftest.o $(OBJ)/mcu/board_mps2.o $(OBJ)/mcu/mcu_model.o
MCU_SELFTEST_LINK := -nostartfiles --specs=rdimon.specs -T tests/mcu/mps2.ld -Wl,--gc-sections

$(OBJ)/mcu/selftest.o: tests/mcu/selftest.c
	$(call compile,$(CORE_CFLAGS) -Itests/mcu)
# start-up code: inline assembly and the vector table, so GNU C (no -pedantic)
$(OBJ)/mcu/board_mps2.o: tests/mcu/board_mps2.c
	$(call compile,-std=gnu99 -Wall -Wextra -Werror -O2 -Itests/mcu)
$(MCU_SELFTEST_ELF): $(MCU_SELFTEST_OBJS) $(CORE_LIB) tests/mcu/mps2.ld
	$(call link,$(CFLAGS) $(MCU_SELFTEST_LINK) -Wl$(comma)-Map=$(@:.elf=.map),$(CORE_LDLIBS))

mcu-inner: $(CORE_LIB) $(MCU_ELF) $(MCU_SELFTEST_ELF)
	$(Q)$(PYTHON3) tests/proofs/check_symbols.py --nm $(CROSS_COMPILE)nm --allow $(PROOF_ALLOW) \
	    --label '$(BUILD_DIR) core objects' $(CORE_OBJS)
	$(Q)$(PYTHON3) tests/proofs/check_symbols.py --nm $(CROSS_COMPILE)nm --deny-only \
	    --label '$(MCU_ELF)' $(MCU_ELF)

ALL_OBJS += $(MCU_LINK_OBJS) $(MCU_SELFTEST_OBJS)

# --- the self-test on the host: the reference results (top-level make) -------------------
#   $(MCU_HOST_SELFTEST)        bin/sbms-mcu-selftest        double, libsbms.a
#   $(MCU_HOST_SELFTEST_FLOAT)  bin/sbms-mcu-selftest-float  float, libsbms_float.a
# tools/tests/test_mcu_qemu.py runs them beside the MPS2 builds under qemu-system-arm;
# `make mcu-qemu` writes the target's instruction counts (python3 -m sbms_tools.mcu_qemu).
MCU_HOST_OBJ            := $(OBJ)/mcu-host
MCU_HOST_SELFTEST       := $(BIN)/sbms-mcu-selftest
MCU_HOST_SELFTEST_FLOAT := $(BIN)/sbms-mcu-selftest-float
MCU_HOST_OBJS       := $(MCU_HOST_OBJ)/double/selftest.o $(MCU_HOST_OBJ)/double/board_host.o $(MCU_HOST_OBJ)/double/mcu_model.o
MCU_HOST_FLOAT_OBJS := $(MCU_HOST_OBJ)/float/selftest.o $(MCU_HOST_OBJ)/float/board_host.o $(MCU_HOST_OBJ)/float/mcu_model.o

$(MCU_HOST_OBJ)/double/%.o: tests/mcu/%.c
	$(call compile,$(CORE_CFLAGS) -Itests/mcu)
$(MCU_HOST_OBJ)/double/mcu_model.o: $(MCU_MODEL_C)
	$(call compile,$(CORE_CFLAGS))
$(MCU_HOST_OBJ)/float/%.o: tests/mcu/%.c
	$(call compile,$(CORE_CFLAGS) -DSBMS_REAL_FLOAT -Itests/mcu)
$(MCU_HOST_OBJ)/float/mcu_model.o: $(MCU_MODEL_C)
	$(call compile,$(CORE_CFLAGS) -DSBMS_REAL_FLOAT)

$(MCU_HOST_SELFTEST): $(MCU_HOST_OBJS) $(CORE_LIB)
	$(call link,,$(CORE_LDLIBS))
# only float objects and libraries (as sbms-controller-float)
$(MCU_HOST_SELFTEST_FLOAT): $(MCU_HOST_FLOAT_OBJS) $(FLOAT_APP_LIB)
	$(call link,,$(CORE_LDLIBS))

ALL_TARGETS += $(MCU_HOST_SELFTEST) $(MCU_HOST_SELFTEST_FLOAT)
ALL_OBJS    += $(MCU_HOST_OBJS) $(MCU_HOST_FLOAT_OBJS)

.PHONY: mcu-qemu
mcu-qemu: mcu $(MCU_HOST_SELFTEST) $(MCU_HOST_SELFTEST_FLOAT)
	$(Q)PYTHONPATH=tools $(PYTHON3) -m sbms_tools.mcu_qemu --mcu-dir $(MCU_DIR) --host-bin $(BIN) \
	    --out $(MCU_DIR)/qemu.json --md $(MCU_DIR)/qemu.md

# `make test` (through check) builds and checks the MCU libraries wherever the bare-metal
# toolchain is installed, as `make deps` does
ifneq ($(shell command -v $(MCU_CROSS_COMPILE)gcc 2>/dev/null),)
check: mcu
endif
