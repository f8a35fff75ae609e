# firmware/app/app.mk: the controller (library part and LCM node), the logger, their
# tests, and `make sil`. The host test harnesses (sbms-sil, sbms-lcm-pingpong) live in
# sim/ (sim/harness.mk): nothing here includes sim/.
#
#   $(APP_LIB)          libsbms_app.a: controller.c and sil_lcm.c (no main)
#   $(SBMS_CONTROLLER)  bin/sbms-controller   the controller node (controller_node.c)
#   $(SBMS_LCM_LOG)     bin/sbms-lcm-log      an lcm-logger that does not drop at lockstep rates
#
#   make sil [SIL_NAME=..] [SIL_MODE=lockstep|realtime|inproc] [SIL_DURATION=12]
#            [SIL_WN=20 | SIL_GAINS=kp,kv] [SIL_MODEL=..] [SIL_PLANT_MODEL=..]
#            [SIL_GOAL=a,b,..] [SIL_TRAJ_DURATION=10] [SIL_RATE=1000] [SIL_ARGS=..]
#            [SIL_CONTROLLER=double|float]  (float: bin/sbms-controller-float, mk/float_app.mk)
#   writes runs/$(SIL_NAME)/ (see tools/sbms_tools/sil.py).
#   make sil SIL_SCENARIO=reach|reach-rns|singular: the task-space scenarios, in-process
#            (tools/sbms_tools/task_sil.py), into runs/<scenario>/; any other SIL_SCENARIO
#            is a fault scenario (tests/scenarios/NAME.json or a path, flown with its own
#            run and first goal: --scenario-run; lockstep when it has no transport or
#            process fault, else realtime through the relay: --mode scenario). A scenario fixes the model, goal and
#            times: SIL_MODE, SIL_MODEL, SIL_PLANT_MODEL, SIL_GOAL, SIL_*DURATION, SIL_RATE, SIL_WN,
#            SIL_GAINS given with it are refused (exit 2).
#
# Needs lcm_types/lcm.mk and sim/sim.mk included before it.

APP_PROG_SRCS := firmware/app/controller_node.c firmware/app/lcm_log.c
APP_LIB_SRCS  := $(filter-out $(APP_PROG_SRCS),$(sort $(wildcard firmware/app/*.c)))
APP_LIB_OBJS  := $(APP_LIB_SRCS:%.c=$(OBJ)/%.o)
APP_LIB       := $(LIB)/libsbms_app.a

TEST_APP_LIB_OBJS := $(APP_LIB_SRCS:%.c=$(TOBJ)/%.o)
TEST_APP_LIB      := $(TLIB)/libsbms_app.a

SBMS_CONTROLLER := $(BIN)/sbms-controller
SBMS_LCM_LOG    := $(BIN)/sbms-lcm-log

# host C with the core's warning list (no -Wconversion: LCM's int/double fields), POSIX
# for the clocks, and the generated LCM headers
APP_CFLAGS := $(HOST_CFLAGS) -pedantic -Wshadow -Wvla -Wcast-qual -Wstrict-prototypes \
              -Wmissing-prototypes -Wdouble-promotion -Ifirmware/app -I$(LCM_C_DIR)
# libsodium: the HMAC of authenticated goals (goal_auth.c)
SODIUM_LIBS ?= -lsodium
APP_LDLIBS := $(LCM_LIBS) $(SODIUM_LIBS) $(PLATFORM_LDLIBS)

$(eval $(call compile-rules,firmware/app,APP_CFLAGS))

# the generated headers must exist before anything here compiles
$(APP_LIB_OBJS) $(TEST_APP_LIB_OBJS) $(APP_PROG_SRCS:%.c=$(OBJ)/%.o): $(LCM_C_HDRS)

$(APP_LIB): $(APP_LIB_OBJS)
	$(archive)

$(TEST_APP_LIB): $(TEST_APP_LIB_OBJS)
	$(archive)

$(SBMS_CONTROLLER): $(OBJ)/firmware/app/controller_node.o $(APP_LIB) $(LCM_LIB) $(PLATFORM_LIB) $(CORE_LIB)
	$(call link,,$(APP_LDLIBS))

# unit tests of this area: the supervisor links the controller; the law's test uses the
# plant's independent dynamics as a reference
$(TOBJ)/tests/test_controller.o $(TOBJ)/tests/test_ctrl.o: HOST_CFLAGS += -Ifirmware/app -Isim -I$(LCM_C_DIR)
$(TOBJ)/tests/test_controller.o $(TOBJ)/tests/test_ctrl.o: $(LCM_C_HDRS)
TEST_EXTRA_test_controller := $(TEST_APP_LIB)
TEST_EXTRA_test_ctrl       := $(TEST_SIM_LIB)
# base-attitude supervision of goals, flown on the plant in lockstep
$(TOBJ)/tests/test_controller_task.o: HOST_CFLAGS += -Ifirmware/app -Isim -I$(LCM_C_DIR)
$(TOBJ)/tests/test_controller_task.o: $(LCM_C_HDRS)
TEST_EXTRA_test_controller_task := $(TEST_APP_LIB) $(TEST_SIM_LIB)
# the no-allocation check of the lockstep loop: controller I/O and the plant node
$(TOBJ)/tests/test_controller_alloc.o: HOST_CFLAGS += -Ifirmware/app -Isim -I$(LCM_C_DIR)
$(TOBJ)/tests/test_controller_alloc.o: $(LCM_C_HDRS)
TEST_EXTRA_test_controller_alloc  := $(TEST_APP_LIB) $(TEST_SIM_LIB) $(LCM_LIB)
TEST_LDLIBS_test_controller_alloc := $(LCM_LIBS)
# authenticated goals (goal_auth.c, libsodium)
$(TOBJ)/tests/test_goal_auth.o: HOST_CFLAGS += -Ifirmware/app -I$(LCM_C_DIR)
$(TOBJ)/tests/test_goal_auth.o: $(LCM_C_HDRS)
TEST_EXTRA_test_goal_auth  := $(TEST_APP_LIB) $(LCM_LIB)
# read, sodium_init and the encoders wrapped for fault injection (tests/test_goal_auth.c)
TEST_LDLIBS_test_goal_auth := $(LCM_LIBS) -Wl,--wrap=read -Wl,--wrap=sodium_init -Wl,--wrap=sbms_goal_t_encode \
                              -Wl,--wrap=sbms_ee_goal_t_encode
# the controller's node layer (controller_io) over LCM memq://: stream, clocks, goals
$(TOBJ)/tests/test_controller_node.o: HOST_CFLAGS += -Ifirmware/app -Isim -I$(LCM_C_DIR)
$(TOBJ)/tests/test_controller_node.o: $(LCM_C_HDRS)
TEST_EXTRA_test_controller_node  := $(TEST_APP_LIB) $(TEST_SIM_LIB) $(LCM_LIB)
TEST_LDLIBS_test_controller_node := $(LCM_LIBS)

# the supervisor's decisions one condition at a time, with the law and the planner wrapped
# for fault injection (tests/test_supervisor.c: __wrap_sbms_ctrl_step, __wrap_sbms_traj_plan,
# __wrap_sbms_rac_step and the planners of the task-space goals)
$(TOBJ)/tests/test_supervisor.o: HOST_CFLAGS += -Ifirmware/app
TEST_EXTRA_test_supervisor  := $(TEST_APP_LIB)
TEST_LDLIBS_test_supervisor := -Wl,--wrap=sbms_ctrl_step -Wl,--wrap=sbms_traj_plan -Wl,--wrap=sbms_rac_step \
                               -Wl,--wrap=sbms_task_line_plan -Wl,--wrap=sbms_rac_predict_begin \
                               -Wl,--wrap=sbms_task_predict_joint_begin -Wl,--wrap=sbms_task_predict_joint_advance

# the supervisor's table against firmware/app/README.md's mode table
$(TOBJ)/tests/test_supervisor_table.o: HOST_CFLAGS += -Ifirmware/app -DSBMS_APP_README='"$(abspath firmware/app/README.md)"'
TEST_EXTRA_test_supervisor_table := $(TEST_APP_LIB)

$(SBMS_LCM_LOG): $(OBJ)/firmware/app/lcm_log.o $(LCM_LIB) $(PLATFORM_LIB)
	$(call link,,$(LCM_LIBS))

APP_BINS := $(SBMS_CONTROLLER) $(SBMS_SIL) $(SBMS_PINGPONG) $(SBMS_LCM_LOG)
ALL_TARGETS += $(APP_LIB) $(APP_BINS)
ALL_OBJS    += $(APP_LIB_OBJS) $(TEST_APP_LIB_OBJS) $(APP_PROG_SRCS:%.c=$(OBJ)/%.o)

# --- make sil ----------------------------------------------------------------------------
SIL_NAME          ?= paper
SIL_MODE          ?= lockstep
SIL_DURATION      ?= 12
SIL_TRAJ_DURATION ?= 10
SIL_RATE          ?= 1000
SIL_WN            ?= 20
SIL_GAINS         ?=
SIL_MODEL         ?= models/table1.json
SIL_PLANT_MODEL   ?= $(SIL_MODEL)
SIL_GOAL          ?= 0.3,0.2,0.1,0.6,0.5,0.4
SIL_ARGS          ?=
SIL_CONTROLLER    ?=
SIL_SCENARIO      ?=

SIL_PY = PYTHONPATH=tools:$(LCM_PY_DIR) $(PYTHON) -m sbms_tools.sil
SIL_TASK_SCENARIOS := reach reach-rns singular
SIL_TASK_PY = PYTHONPATH=tools:$(LCM_PY_DIR) $(PYTHON) -m sbms_tools.task_sil

# every shipped fault scenario over UDP, its aims judged (tools/sbms_tools/sil_scenarios.py;
# 28 runs over UDP, 18 lockstep and 10 real time, about 4 minutes; not in make test, which
# flies three: .ci/run runs it)
.PHONY: sil-scenarios
sil-scenarios: deps
	$(Q)$(MAKE) --no-print-directory sil-bins $(BIN)/sbms-fault-relay
	$(Q)PYTHONPATH=tools:$(LCM_PY_DIR) $(PYTHON) -m sbms_tools.sil_scenarios --bin-dir '$(BIN)' \
	    --gen-py '$(LCM_PY_DIR)' --out '$(BUILD_DIR)/sil-scenarios'

.PHONY: sil sil-bins
sil-bins: $(APP_BINS) $(SBMS_PLANT) $(SBMS_EVAL) $(LCM_PY_STAMP)

# a scenario fixes its model, plant model, goal and times: the options naming them are
# refused with one (rather than ignored without a word)
SIL_FIXED_BY_SCENARIO := SIL_MODE SIL_MODEL SIL_PLANT_MODEL SIL_GOAL SIL_TRAJ_DURATION SIL_DURATION SIL_RATE SIL_WN SIL_GAINS
SIL_REFUSED = make sil: SIL_SCENARIO=$(strip $(SIL_SCENARIO)) fixes its own model, goal and times, so $(SIL_SET_BY_USER) cannot be given with it (fly a copy of the scenario file with its values changed)
SIL_SET_BY_USER = $(strip $(foreach v,$(SIL_FIXED_BY_SCENARIO),$(if $(filter command% environment%,$(origin $(v))),$(v))))

sil: deps
ifneq ($(strip $(SIL_SCENARIO)),)
	$(if $(SIL_SET_BY_USER),@echo '$(SIL_REFUSED)' >&2; exit 2)
endif
	$(Q)$(MAKE) --no-print-directory sil-bins
ifneq ($(filter $(strip $(SIL_SCENARIO)),$(SIL_TASK_SCENARIOS)),)
	$(Q)$(SIL_TASK_PY) --scenario '$(strip $(SIL_SCENARIO))' --bin-dir '$(BIN)' --gen-py '$(LCM_PY_DIR)'
else
	$(Q)$(SIL_PY) --name '$(SIL_NAME)' --mode '$(SIL_MODE)' --duration '$(SIL_DURATION)' \
	    --traj-duration '$(SIL_TRAJ_DURATION)' --rate '$(SIL_RATE)' \
	    $(if $(strip $(SIL_GAINS)),--gains '$(SIL_GAINS)',--wn '$(SIL_WN)') \
	    --model '$(SIL_MODEL)' --plant-model '$(SIL_PLANT_MODEL)' --goal '$(SIL_GOAL)' \
	    --bin-dir '$(BIN)' --gen-py '$(LCM_PY_DIR)' \
	    $(if $(filter-out double,$(strip $(SIL_CONTROLLER))),--controller-bin '$(BIN)/sbms-controller-$(strip $(SIL_CONTROLLER))') \
	    $(if $(strip $(SIL_SCENARIO)),--mode scenario --faults '$(strip $(SIL_SCENARIO))' --scenario-run) $(SIL_ARGS)
endif
