# sim/harness.mk: the host test harnesses, which link both sides (included after
# firmware/app/app.mk, whose controller library they use):
#
#   $(SBMS_SIL)       bin/sbms-sil           plant + controller in one process (sil_inproc.c)
#   $(SBMS_PINGPONG)  bin/sbms-lcm-pingpong  bare LCM round trips of the SIL message sizes
#   $(SBMS_FAULT_RELAY) bin/sbms-fault-relay transport faults between two LCM URLs (fault_relay.c)
#
# They are compiled with the controller's warning list (LCM's int/double fields rule out
# -Wconversion) and see both firmware/app and sim; firmware/ itself never sees sim/.

HARNESS_CFLAGS := $(APP_CFLAGS) -Isim
$(SIM_HARNESS_SRCS:%.c=$(OBJ)/%.o): SIM_CFLAGS = $(HARNESS_CFLAGS)
$(SIM_HARNESS_SRCS:%.c=$(TOBJ)/%.o): SIM_CFLAGS = $(HARNESS_CFLAGS)

$(SBMS_SIL): $(OBJ)/sim/sil_inproc.o $(APP_LIB) $(SIM_LIB) $(LCM_LIB) $(PLATFORM_LIB) $(CORE_LIB)
	$(call link,,$(APP_LDLIBS))

$(SBMS_PINGPONG): $(OBJ)/sim/lcm_pingpong.o $(APP_LIB) $(LCM_LIB) $(PLATFORM_LIB) $(CORE_LIB)
	$(call link,,$(LCM_LIBS) $(SODIUM_LIBS) $(CORE_LDLIBS))

$(SBMS_FAULT_RELAY): $(OBJ)/sim/fault_relay.o $(SIM_LIB) $(LCM_LIB) $(PLATFORM_LIB) $(CORE_LIB)
	$(call link,,$(APP_LDLIBS))

ALL_TARGETS += $(SBMS_FAULT_RELAY)
sil-bins: $(SBMS_FAULT_RELAY)
