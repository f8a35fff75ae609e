# mk/core.mk: the firmware core, libsbms.a, from firmware/src/*.c.

CORE_SRCS := $(sort $(wildcard firmware/src/*.c))
CORE_OBJS := $(CORE_SRCS:%.c=$(OBJ)/%.o)
CORE_LIB  := $(LIB)/libsbms.a

# the same sources with the sanitizers, for the test programs
TEST_CORE_OBJS := $(CORE_SRCS:%.c=$(TOBJ)/%.o)
TEST_CORE_LIB  := $(TLIB)/libsbms.a

$(eval $(call compile-rules,firmware/src,CORE_CFLAGS))

$(CORE_LIB): $(CORE_OBJS)
	$(archive)

$(TEST_CORE_LIB): $(TEST_CORE_OBJS)
	$(archive)

ALL_TARGETS += $(CORE_LIB)
ALL_OBJS    += $(CORE_OBJS) $(TEST_CORE_OBJS)
