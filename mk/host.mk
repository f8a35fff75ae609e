# mk/host.mk: host-only C in tools/host/ (sbms-eval): its library (the per-line handler,
# eval_line.c) and the programs. A program is one tools/host/<name>.c with main(); list it
# in HOST_PROGS as <name> and it becomes $(BIN)/<name with - for _>, linked with the host
# library, the platform library (mk/platform.mk) and the core.

HOST_PROGS := sbms_eval

HOST_PROG_SRCS := $(HOST_PROGS:%=tools/host/%.c)
HOST_LIB_SRCS  := $(filter-out $(HOST_PROG_SRCS),$(sort $(wildcard tools/host/*.c)))
HOST_LIB_OBJS  := $(HOST_LIB_SRCS:%.c=$(OBJ)/%.o)
HOST_LIB       := $(LIB)/libsbms_host.a
HOST_BINS      := $(foreach p,$(HOST_PROGS),$(BIN)/$(subst _,-,$(p)))
HOST_LDLIBS    := $(PLATFORM_LDLIBS)
# tools/ may use everything below it: the platform, the core and its own headers
HOST_TOOL_CFLAGS := $(HOST_CFLAGS) -Itools/host

TEST_HOST_LIB_OBJS := $(HOST_LIB_SRCS:%.c=$(TOBJ)/%.o)
TEST_HOST_LIB      := $(TLIB)/libsbms_host.a

SBMS_EVAL := $(BIN)/sbms-eval

$(eval $(call compile-rules,tools/host,HOST_TOOL_CFLAGS))

$(HOST_LIB): $(HOST_LIB_OBJS)
	$(archive)

$(TEST_HOST_LIB): $(TEST_HOST_LIB_OBJS)
	$(archive)

# $(BIN)/sbms-eval from tools/host/sbms_eval.c, and so on
.SECONDEXPANSION:
$(HOST_BINS): $(BIN)/%: $(OBJ)/tools/host/$$(subst -,_,$$*).o $(HOST_LIB) $(PLATFORM_LIB) $(CORE_LIB)
	$(call link,,$(HOST_LDLIBS))

ALL_TARGETS += $(HOST_LIB) $(HOST_BINS)
ALL_OBJS    += $(HOST_LIB_OBJS) $(HOST_PROG_SRCS:%.c=$(OBJ)/%.o) $(TEST_HOST_LIB_OBJS)
