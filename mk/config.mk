# mk/config.mk: toolchain, build tree, flags, quiet output, the compile-rule generator.

# --- toolchain --------------------------------------------------------------------------
# CROSS_COMPILE=aarch64-linux-gnu- (or arm-none-eabi-) selects a cross toolchain; an
# explicit CC=... or AR=... on the command line or in the environment still wins.
CROSS_COMPILE ?=
ifeq ($(origin CC),default)
CC := $(CROSS_COMPILE)gcc
endif
ifeq ($(origin AR),default)
AR := $(CROSS_COMPILE)ar
endif

# --- build tree -------------------------------------------------------------------------
BUILD_DIR ?= build/host
OBJ  := $(BUILD_DIR)/obj
LIB  := $(BUILD_DIR)/lib
BIN  := $(BUILD_DIR)/bin
TST  := $(BUILD_DIR)/tests
TOBJ := $(TST)/obj
TLIB := $(TST)/lib

# --- flags ------------------------------------------------------------------------------
# User CPPFLAGS, CFLAGS, LDFLAGS and LDLIBS are empty by default and always come last, so
# `make CFLAGS=-O0` overrides the -O2 below.
CPPFLAGS ?=
CFLAGS   ?=
LDFLAGS  ?=
LDLIBS   ?=

# the firmware core: strict C99, libm only
CORE_CFLAGS := -std=c99 -pedantic -Wall -Wextra -Wconversion -Wdouble-promotion -Wshadow \
               -Wvla -Wcast-qual -Wstrict-prototypes -Wmissing-prototypes -Werror -O2 \
               -Ifirmware/include
CORE_LDLIBS := -lm

# host C (firmware/platform, firmware/app, sim, tools, tests): the core's headers and the
# platform layer's (firmware/platform/README.md); tools/host adds its own (mk/host.mk)
HOST_CFLAGS := -std=c99 -D_POSIX_C_SOURCE=200809L -Wall -Wextra -Werror -O2 -g \
               -Ifirmware/include -Ifirmware/platform
CJSON_LIBS  ?= -lcjson
CMOCKA_LIBS ?= -lcmocka

# Test programs and the objects they link are built a second time with these sanitizers
# (empty for none, e.g. under qemu-user). UB is made fatal so that a test fails on it.
SANITIZE ?= address,undefined
SAN_FLAGS := $(if $(strip $(SANITIZE)),-fsanitize=$(SANITIZE) -fno-sanitize-recover=all -fno-omit-frame-pointer)

# --- quiet output -----------------------------------------------------------------------
V ?= 0
ifeq ($(V),1)
Q :=
msg :=
else
Q := @
msg = @printf '  %-7s %s\n' '$(1)' '$(2)';
endif

# --- common recipes ---------------------------------------------------------------------
# $(call compile,FLAGS): one C file to one object with its .d file.
define compile
	$(call msg,CC,$@)
	@mkdir -p $(@D)
	$(Q)$(CC) $(1) $(CPPFLAGS) $(CFLAGS) -MMD -MP -c -o $@ $<
endef

# $(call archive): a static library from the object prerequisites, rebuilt from scratch
# so that objects of deleted sources do not linger in it.
define archive
	$(call msg,AR,$@)
	@mkdir -p $(@D)
	$(Q)rm -f $@ && $(AR) rcs $@ $(filter %.o,$^)
endef

# $(call link,EXTRA_FLAGS,LIBS): a program from its .o and .a prerequisites, in order.
define link
	$(call msg,LD,$@)
	@mkdir -p $(@D)
	$(Q)$(CC) $(1) $(LDFLAGS) -o $@ $(filter %.o %.a,$^) $(2) $(LDLIBS)
endef

# $(call compile-rules,SRCDIR,FLAGS_VAR): pattern rules for every C file below SRCDIR,
# into $(OBJ)/SRCDIR/ with $(FLAGS_VAR) and into $(TOBJ)/SRCDIR/ with the sanitizers too.
define compile-rules
$$(OBJ)/$(1)/%.o: $(1)/%.c
	$$(call compile,$$($(2)))
$$(TOBJ)/$(1)/%.o: $(1)/%.c
	$$(call compile,$$($(2)) $$(SAN_FLAGS) -g)
endef

# Filled by the fragments: what `make all` builds, and every object (for the .d files).
ALL_TARGETS :=
ALL_OBJS :=

.SUFFIXES:
.DELETE_ON_ERROR:
