# tools/ground/ground.mk: operator (ground-side) programs that talk to the nodes over LCM.
#
#   $(SBMS_GOAL)  bin/sbms-goal  sends one goal, signed with --key (firmware/app/goal_auth.h)
#
# Included after firmware/app/app.mk (it links the controller's library for the signing code).

SBMS_GOAL := $(BIN)/sbms-goal
GROUND_CFLAGS := $(APP_CFLAGS)

$(eval $(call compile-rules,tools/ground,GROUND_CFLAGS))
$(OBJ)/tools/ground/sbms_goal.o: $(LCM_C_HDRS)

$(SBMS_GOAL): $(OBJ)/tools/ground/sbms_goal.o $(APP_LIB) $(LCM_LIB) $(PLATFORM_LIB) $(CORE_LIB)
	$(call link,,$(APP_LDLIBS))

ALL_TARGETS += $(SBMS_GOAL)
ALL_OBJS    += $(OBJ)/tools/ground/sbms_goal.o
sil-bins: $(SBMS_GOAL)
