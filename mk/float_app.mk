# mk/float_app.mk: the controller node in single precision.
#
#   $(SBMS_CONTROLLER_FLOAT)  bin/sbms-controller-float: controller_node.c and the app's
#                             library sources (controller.c, controller_io.c) compiled with
#                             -DSBMS_REAL_FLOAT, linked with $(FLOAT_APP_LIB)
#   $(FLOAT_APP_LIB)          lib/libsbms_float.a: the core (firmware/src) and the model
#                             loader (firmware/platform) in float, without the sanitizers (the
#                             sanitized float library of tests/test_float.c is mk/proofs.mk's)
#
# Same options, messages and summary as sbms-controller; only sbms_real differs (the summary
# says "real":"float"). LCM's messages stay double, so every state, goal and command field
# is converted at the boundary; -Wfloat-conversion (with -Werror) keeps each narrowing
# double -> float an explicit cast. `make sil SIL_CONTROLLER=float` flies it against the
# double plant (firmware/app/app.mk, tools/sbms_tools/sil.py --controller-bin).
#
# Objects go to $(BUILD_DIR)/float/obj/<source path>.o. Needs lcm_types/lcm.mk and
# firmware/app/app.mk included before it.

FLOAT_APP_OBJ := $(BUILD_DIR)/float/obj
FLOAT_APP_LIB := $(LIB)/libsbms_float.a
SBMS_CONTROLLER_FLOAT := $(BIN)/sbms-controller-float

FLOAT_APP_LIB_OBJS  := $(CORE_SRCS:%.c=$(FLOAT_APP_OBJ)/%.o) $(PLATFORM_SRCS:%.c=$(FLOAT_APP_OBJ)/%.o)
FLOAT_APP_NODE_OBJS := $(APP_LIB_SRCS:%.c=$(FLOAT_APP_OBJ)/%.o) $(FLOAT_APP_OBJ)/firmware/app/controller_node.o

FLOAT_FLAGS := -DSBMS_REAL_FLOAT -Wdouble-promotion -Wfloat-conversion

$(FLOAT_APP_OBJ)/firmware/src/%.o: firmware/src/%.c
	$(call compile,$(CORE_CFLAGS) $(FLOAT_FLAGS))
$(FLOAT_APP_OBJ)/firmware/platform/%.o: firmware/platform/%.c
	$(call compile,$(PLATFORM_CFLAGS) $(FLOAT_FLAGS))
$(FLOAT_APP_OBJ)/firmware/app/%.o: firmware/app/%.c
	$(call compile,$(APP_CFLAGS) $(FLOAT_FLAGS))

# the generated headers must exist before the app's sources compile
$(FLOAT_APP_NODE_OBJS): $(LCM_C_HDRS)

$(FLOAT_APP_LIB): $(FLOAT_APP_LIB_OBJS)
	$(archive)

# only float objects and libraries: no double sbms_* symbol can be linked in
$(SBMS_CONTROLLER_FLOAT): $(FLOAT_APP_NODE_OBJS) $(FLOAT_APP_LIB) $(LCM_LIB)
	$(call link,,$(APP_LDLIBS))

# `make sil` builds it with the other SIL programs (SIL_CONTROLLER=float selects it)
sil-bins: $(SBMS_CONTROLLER_FLOAT)

ALL_TARGETS += $(FLOAT_APP_LIB) $(SBMS_CONTROLLER_FLOAT)
ALL_OBJS    += $(FLOAT_APP_LIB_OBJS) $(FLOAT_APP_NODE_OBJS)

# $(SBMS_SIL_FLOAT) bin/sbms-sil-float: sbms-sil (sim/harness.mk) with the controller and
# the core in single precision: sil_inproc.c, the app's library sources and the plant's
# sources (sim/*.c) compiled with -DSBMS_REAL_FLOAT, linked with $(FLOAT_APP_LIB) only. The
# plant integrates in double whatever sbms_real is (sim/plant.h); what the float build
# changes on its side is the model it is given, loaded by the float loader, so the plant's
# parameters are the model file's numbers rounded to float (relative 6e-8).
SBMS_SIL_FLOAT := $(BIN)/sbms-sil-float
FLOAT_SIL_OBJS := $(FLOAT_APP_OBJ)/sim/sil_inproc.o $(APP_LIB_SRCS:%.c=$(FLOAT_APP_OBJ)/%.o) \
                  $(SIM_LIB_SRCS:%.c=$(FLOAT_APP_OBJ)/%.o)

# the plant's sources with sim/'s warning list, sil_inproc.c with the harness's (sim/harness.mk)
FLOAT_SIM_CFLAGS = $(SIM_CFLAGS)
$(FLOAT_APP_OBJ)/sim/sil_inproc.o: FLOAT_SIM_CFLAGS = $(HARNESS_CFLAGS)
$(FLOAT_APP_OBJ)/sim/%.o: sim/%.c
	$(call compile,$(FLOAT_SIM_CFLAGS) $(FLOAT_FLAGS))
$(FLOAT_SIL_OBJS): $(LCM_C_HDRS)

$(SBMS_SIL_FLOAT): $(FLOAT_SIL_OBJS) $(FLOAT_APP_LIB) $(LCM_LIB)
	$(call link,,$(APP_LDLIBS))

sil-bins: $(SBMS_SIL_FLOAT)
ALL_TARGETS += $(SBMS_SIL_FLOAT)
ALL_OBJS    += $(FLOAT_SIL_OBJS)
