# sim/sim.mk: the simulated plant (sim/*.c).
#
#   $(SIM_LIB)      libsbms_sim.a: the plant (spatial.c, plant.c) and the node pieces
#                   (plant_node.c, which needs $(LCM_LIB) $(LCM_LIBS) when linked)
#   $(SBMS_PLANT)   bin/sbms-plant, the plant node (plant_node_main.c)
#   $(SBMS_SIL), $(SBMS_PINGPONG)  host test harnesses built by sim/harness.mk (after the
#                   controller's fragment, whose library they link): bin/sbms-sil (plant
#                   and controller in one process, sil_inproc.c) and bin/sbms-lcm-pingpong
#                   (bare LCM round trips, lcm_pingpong.c)
#   tests/test_plant.c links the sanitized $(TEST_SIM_LIB); it finds models/ from the
#   repository root (or $SBMS_MODELS_DIR).
#
# Needs lcm_types/lcm.mk (LCM_C_DIR, LCM_C_HDRS, LCM_LIB) included before it.

SIM_HARNESS_SRCS := sim/sil_inproc.c sim/lcm_pingpong.c sim/fault_relay.c
SIM_PROG_SRCS := sim/plant_node_main.c $(SIM_HARNESS_SRCS)
SIM_LIB_SRCS  := $(filter-out $(SIM_PROG_SRCS),$(sort $(wildcard sim/*.c)))
SIM_LIB_OBJS  := $(SIM_LIB_SRCS:%.c=$(OBJ)/%.o)
SIM_LIB       := $(LIB)/libsbms_sim.a
SBMS_PLANT    := $(BIN)/sbms-plant
SBMS_SIL      := $(BIN)/sbms-sil
SBMS_PINGPONG := $(BIN)/sbms-lcm-pingpong
SBMS_FAULT_RELAY := $(BIN)/sbms-fault-relay

TEST_SIM_LIB_OBJS := $(SIM_LIB_SRCS:%.c=$(TOBJ)/%.o)
TEST_SIM_LIB      := $(TLIB)/libsbms_sim.a

# host code with the core's warning list; it also sees the generated LCM headers
SIM_CFLAGS := $(HOST_CFLAGS) -pedantic -Wconversion -Wdouble-promotion -Wshadow -Wvla -Wcast-qual \
              -Wstrict-prototypes -Wmissing-prototypes -Isim -I$(LCM_C_DIR)

$(eval $(call compile-rules,sim,SIM_CFLAGS))

# the generated headers must exist before anything in sim/ compiles
$(SIM_LIB_OBJS) $(TEST_SIM_LIB_OBJS) $(SIM_PROG_SRCS:%.c=$(OBJ)/%.o): $(LCM_C_HDRS)

$(SIM_LIB): $(SIM_LIB_OBJS)
	$(archive)

$(TEST_SIM_LIB): $(TEST_SIM_LIB_OBJS)
	$(archive)

$(SBMS_PLANT): $(OBJ)/sim/plant_node_main.o $(SIM_LIB) $(LCM_LIB) $(PLATFORM_LIB) $(CORE_LIB)
	$(call link,,$(LCM_LIBS) $(PLATFORM_LDLIBS))

# tests/test_plant.c: the plant, its node pieces (driven by direct calls and memq://)
$(TOBJ)/tests/test_plant.o: HOST_CFLAGS += -Isim -I$(LCM_C_DIR)
$(TOBJ)/tests/test_plant.o: $(LCM_C_HDRS)
TEST_EXTRA_test_plant  := $(TEST_SIM_LIB) $(LCM_LIB)
TEST_LDLIBS_test_plant := $(LCM_LIBS)

ALL_TARGETS += $(SIM_LIB) $(SBMS_PLANT)
ALL_OBJS    += $(SIM_LIB_OBJS) $(TEST_SIM_LIB_OBJS) $(SIM_PROG_SRCS:%.c=$(OBJ)/%.o)

# tests/test_plant_node_*.c: the node's off-nominal cases, each its own program
PLANT_NODE_TESTS := $(patsubst tests/%.c,%,$(wildcard tests/test_plant_node_*.c))
$(PLANT_NODE_TESTS:%=$(TOBJ)/tests/%.o): HOST_CFLAGS += -Isim -I$(LCM_C_DIR)
$(PLANT_NODE_TESTS:%=$(TOBJ)/tests/%.o): $(LCM_C_HDRS)
$(foreach t,$(PLANT_NODE_TESTS),$(eval TEST_EXTRA_$(t) := $$(TEST_SIM_LIB) $$(LCM_LIB))$(eval TEST_LDLIBS_$(t) := $$(LCM_LIBS)))
# the flood test publishes from a second thread
TEST_LDLIBS_test_plant_node_flood += -pthread

# tests/test_fault_net.c: the simulated lossy channel
$(TOBJ)/tests/test_fault_net.o: HOST_CFLAGS += -Isim
TEST_EXTRA_test_fault_net := $(TEST_SIM_LIB)

# tests/test_fault.c: the fault model and the payload capture of the plant
$(TOBJ)/tests/test_fault.o: HOST_CFLAGS += -Isim -I$(LCM_C_DIR)
$(TOBJ)/tests/test_fault.o: $(LCM_C_HDRS)
TEST_EXTRA_test_fault := $(TEST_SIM_LIB)
