# lcm_types/lcm.mk: code generated from the LCM types (lcm_types/*.lcm, package sbms).
#
#   $(LCM_C_DIR)/sbms_<type>.c/.h   C bindings (lcm-gen -c), compiled into $(LCM_LIB)
#   $(LCM_PY_DIR)/sbms/<type>.py    Python bindings (lcm-gen -p), for tools/
#
# The generated code stays in the build tree and is compiled with its own, non-strict flags
# (lcm-gen's C output does not pass the core's -pedantic -Werror list). Users of the C
# bindings add -I$(LCM_C_DIR) and link $(LCM_LIB) $(LCM_LIBS).

LCM_GEN   ?= lcm-gen
LCM_LIBS  ?= -llcm

LCM_TYPES   := $(sort $(wildcard lcm_types/*.lcm))
LCM_C_DIR   := $(BUILD_DIR)/gen/lcm
LCM_PY_DIR  := $(BUILD_DIR)/gen/py
LCM_C_SRCS  := $(LCM_TYPES:lcm_types/%.lcm=$(LCM_C_DIR)/%.c)
LCM_C_HDRS  := $(LCM_TYPES:lcm_types/%.lcm=$(LCM_C_DIR)/%.h)
LCM_OBJS    := $(LCM_C_SRCS:$(LCM_C_DIR)/%.c=$(OBJ)/gen/lcm/%.o)
LCM_LIB     := $(LIB)/libsbms_lcm.a
LCM_PY_STAMP := $(LCM_PY_DIR)/.stamp

# generated code: C99 with POSIX, no warning list, no -Werror
LCM_CFLAGS := -std=gnu99 -O2 -g -I$(LCM_C_DIR)

# one .lcm file gives its .c and .h together (a grouped pattern rule)
$(LCM_C_DIR)/%.c $(LCM_C_DIR)/%.h: lcm_types/%.lcm
	$(call msg,LCMGEN,$<)
	@mkdir -p $(LCM_C_DIR)
	$(Q)$(LCM_GEN) -c --c-cpath $(LCM_C_DIR) --c-hpath $(LCM_C_DIR) $<

$(OBJ)/gen/lcm/%.o: $(LCM_C_DIR)/%.c $(LCM_C_HDRS)
	$(call compile,$(LCM_CFLAGS))

$(LCM_LIB): $(LCM_OBJS)
	$(archive)

# the Python package sbms/ (one module per type) from all types at once
$(LCM_PY_STAMP): $(LCM_TYPES)
	$(call msg,LCMGEN,$(LCM_PY_DIR)/sbms)
	@mkdir -p $(LCM_PY_DIR)
	$(Q)$(LCM_GEN) -p --ppath $(LCM_PY_DIR) $(LCM_TYPES)
	@touch $@

.PHONY: lcm
lcm: $(LCM_LIB) $(LCM_PY_STAMP)

# keep the generated sources after a build (they are intermediate files of the rules above)
.SECONDARY: $(LCM_C_SRCS) $(LCM_C_HDRS)

ALL_TARGETS += $(LCM_LIB) $(LCM_PY_STAMP)
ALL_OBJS    += $(LCM_OBJS)
