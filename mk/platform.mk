# mk/platform.mk: the platform layer, firmware/platform/*.c: the POSIX and libc services
# the nodes run on (real-time set-up, option parser, JSON model loader, LCM URL check,
# floating-point traps, rate-limited log, log ring, file and JSON text checks), one
# sbms_<name>.h each (firmware/platform/README.md). Below the nodes (firmware/app, sim/)
# and the host programs (tools/), above the core: it includes firmware/include and itself,
# libc, POSIX and cJSON, never the nodes, sim/ or tools/ (make proofs: proof-includes).
#
#   $(PLATFORM_LIB)       lib/libsbms_platform.a
#   $(TEST_PLATFORM_LIB)  the same with the sanitizers, for the test programs

PLATFORM_SRCS    := $(sort $(wildcard firmware/platform/*.c))
PLATFORM_OBJS    := $(PLATFORM_SRCS:%.c=$(OBJ)/%.o)
PLATFORM_LIB     := $(LIB)/libsbms_platform.a
PLATFORM_LDLIBS  := $(CJSON_LIBS) $(CORE_LDLIBS)
# the platform's own include path: the core's headers and itself, nothing above
PLATFORM_CFLAGS  := $(HOST_CFLAGS)

TEST_PLATFORM_OBJS := $(PLATFORM_SRCS:%.c=$(TOBJ)/%.o)
TEST_PLATFORM_LIB  := $(TLIB)/libsbms_platform.a

$(eval $(call compile-rules,firmware/platform,PLATFORM_CFLAGS))

$(PLATFORM_LIB): $(PLATFORM_OBJS)
	$(archive)

$(TEST_PLATFORM_LIB): $(TEST_PLATFORM_OBJS)
	$(archive)

ALL_TARGETS += $(PLATFORM_LIB)
ALL_OBJS    += $(PLATFORM_OBJS) $(TEST_PLATFORM_OBJS)
