# mk/bench.mk: `make bench`, the benchmarks of tests/bench/ (see tests/bench/README.md).
#
#   make bench                    sbms-bench: the core's time per evaluation (median, p10, p90
#                                 ns over batches) for $(BENCH_MODELS), then its instruction
#                                 counts under callgrind; writes $(BENCH_OUT)/core.json and
#                                 $(BENCH_OUT)/bench.json and prints Markdown tables
#   make bench BENCH_PINOCCHIO=1  also the reference: Pinocchio (pin==$(PIN_VERSION)) in its own
#                                 venv, pinocchio-bench checked against sbms, both programs
#                                 alternated $(BENCH_ROUNDS) times (medians of medians), the
#                                 side-by-side table with the ratio in bench.json
#
# Both also count, under callgrind, the core and the plant on random models n = 1..12
# (sbms-bench --curve, BENCH_CURVE_COUNT evaluations each) and draw the cost versus n
# into $(BENCH_OUT)/cost_vs_n.png (the counts are in bench.json under "curve").
#
# Both sides are compiled with $(BENCH_OPT) (no -march=native): the core is compiled a
# second time for the bench, into $(OBJ)/bench/, so the shipped -O2 build is untouched.
# Knobs: BENCH_MODELS, BENCH_OPT, BENCH_ROUNDS, BENCH_COUNT (evaluations per figure under
# callgrind), BENCH_ARGS (e.g. --batches 101 --batch-ms 5), CXX.

BENCH_OUT      := build/bench
BENCH_MODELS   ?= models/table1.json models/arm7.json
BENCH_OPT      ?= -O3 -DNDEBUG
BENCH_ROUNDS   ?= 5
BENCH_COUNT    ?= 2000
BENCH_CURVE_COUNT ?= 200
BENCH_ARGS     ?=
BENCH_PINOCCHIO ?= 0

ifeq ($(origin CXX),default)
CXX := $(CROSS_COMPILE)g++
endif

# what `make bench` needs, installed by bench-deps (not by `make deps`: valgrind and the
# Pinocchio reference are for the bench only); valgrind also provides <valgrind/callgrind.h>,
# python3-matplotlib draws the cost-versus-n curve,
# libc6-dev is only a Recommends of gcc, ca-certificates lets pip fetch pin over HTTPS
BENCH_DEB_PACKAGES := gcc libc6-dev make libcjson-dev python3 python3-matplotlib valgrind
PIN_DEB_PACKAGES   := g++ libeigen3-dev python3-venv ca-certificates

# --- sbms-bench -------------------------------------------------------------------------
BENCH_CORE_OBJS := $(CORE_SRCS:%.c=$(OBJ)/bench/%.o)
# the plant (its own kinematics and algebra), also compiled with the bench flags
BENCH_SIM_OBJS  := $(OBJ)/bench/sim/plant.o $(OBJ)/bench/sim/spatial.o
BENCH_MAIN_OBJ  := $(OBJ)/bench/tests/bench/bench_core.o
SBMS_BENCH      := $(BIN)/sbms-bench

# objects are rebuilt when the bench flags change
BENCH_FLAGS_STAMP := $(OBJ)/bench/flags.txt
BENCH_FLAGS_TEXT  := $(BENCH_OPT) | $(CPPFLAGS) | $(CFLAGS) | $(CXX) | $(CXXFLAGS)

$(BENCH_FLAGS_STAMP): FORCE
	@mkdir -p $(@D)
	@echo '$(BENCH_FLAGS_TEXT)' | cmp -s - $@ 2>/dev/null || echo '$(BENCH_FLAGS_TEXT)' > $@

$(OBJ)/bench/firmware/src/%.o: firmware/src/%.c $(BENCH_FLAGS_STAMP)
	$(call compile,$(CORE_CFLAGS) $(BENCH_OPT))

$(OBJ)/bench/sim/%.o: sim/%.c $(BENCH_FLAGS_STAMP)
	$(call compile,$(SIM_CFLAGS) $(BENCH_OPT))

$(BENCH_MAIN_OBJ): tests/bench/bench_core.c $(BENCH_FLAGS_STAMP)
	$(call compile,$(HOST_CFLAGS) -Isim $(BENCH_OPT) '-DBENCH_CFLAGS="$(strip $(BENCH_OPT))"')

$(SBMS_BENCH): $(BENCH_MAIN_OBJ) $(PLATFORM_LIB) $(BENCH_CORE_OBJS) $(BENCH_SIM_OBJS)
	$(call link,,$(PLATFORM_LDLIBS))

# --- pinocchio-bench (only with BENCH_PINOCCHIO=1) --------------------------------------
PIN_VERSION := 4.1.0
PIN_VENV    := $(BENCH_OUT)/pin-venv
PIN_PREFIX  := $(BENCH_OUT)/pin-prefix
PIN_STAMP   := $(PIN_VENV)/.sbms-pin-$(PIN_VERSION).stamp
PIN_MAIN_OBJ := $(OBJ)/bench/tests/bench/pinocchio_bench.o
PIN_BENCH   := $(BIN)/pinocchio-bench

# Pinocchio used header-only (its algorithms compiled here, with BENCH_OPT, like the
# core), with the definitions its CMake package exports for that (pinocchio_headers)
PIN_CXXFLAGS := -std=c++17 -Wall -Wextra -Werror \
                -isystem $(PIN_PREFIX)/include -isystem /usr/include/eigen3 \
                -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
                -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
                -Ifirmware/include -Ifirmware/platform

$(PIN_STAMP): tests/bench/pinocchio.sh
	$(Q)bash tests/bench/pinocchio.sh $(PIN_VENV) $(PIN_VERSION) $(PIN_PREFIX)
	@touch $@

$(PIN_MAIN_OBJ): tests/bench/pinocchio_bench.cpp $(PIN_STAMP) $(BENCH_FLAGS_STAMP)
	$(call msg,CXX,$@ (takes a minute or two))
	@mkdir -p $(@D)
	$(Q)$(CXX) $(PIN_CXXFLAGS) $(BENCH_OPT) '-DBENCH_CXXFLAGS="$(strip $(BENCH_OPT))"' \
	    $(CPPFLAGS) $(CXXFLAGS) -MMD -MP -c -o $@ $<

$(PIN_BENCH): $(PIN_MAIN_OBJ) $(PLATFORM_LIB) $(BENCH_CORE_OBJS)
	$(call msg,LD,$@)
	@mkdir -p $(@D)
	$(Q)$(CXX) $(LDFLAGS) -o $@ $(filter %.o %.a,$^) $(PLATFORM_LDLIBS) $(LDLIBS)

# --- the target -------------------------------------------------------------------------
BENCH_BINS := $(SBMS_BENCH) $(if $(filter 1,$(BENCH_PINOCCHIO)),$(PIN_BENCH))
BENCH_ALL_DEB := $(BENCH_DEB_PACKAGES) $(if $(filter 1,$(BENCH_PINOCCHIO)),$(PIN_DEB_PACKAGES))

.PHONY: bench bench-deps bench-run FORCE

# the packages first, in their own make, so that nothing compiles before they are there
bench: bench-deps
	$(Q)$(MAKE) --no-print-directory bench-run

bench-deps:
	$(Q)$(MAKE) --no-print-directory deps-debian DEB_PACKAGES='$(BENCH_ALL_DEB)'

bench-run: $(BENCH_BINS)
	$(Q)BENCH_OUT='$(BENCH_OUT)' BENCH_MODELS='$(BENCH_MODELS)' BENCH_ROUNDS='$(BENCH_ROUNDS)' \
	    BENCH_COUNT='$(BENCH_COUNT)' BENCH_ARGS='$(BENCH_ARGS)' SBMS_BENCH='$(SBMS_BENCH)' \
	    PIN_BENCH='$(if $(filter 1,$(BENCH_PINOCCHIO)),$(PIN_BENCH))' \
	    BENCH_CURVE_COUNT='$(BENCH_CURVE_COUNT)' BENCH_PYTHON='$(SYSTEM_PYTHON)' \
	    bash tests/bench/run.sh

FORCE:

ALL_OBJS += $(BENCH_CORE_OBJS) $(BENCH_SIM_OBJS) $(BENCH_MAIN_OBJ) $(PIN_MAIN_OBJ)

# --- make bench-rt: the real-time loop against the machine's own limit -------------------
#
#   make bench-rt   sbms-rt-probe (tests/bench/rt_probe.c: the node's loop without its work)
#                   and sbms-controller --mode realtime, alternated with identical settings
#                   inside a private network namespace, the plant publishing states at
#                   1 kHz throughout; writes $(BENCH_OUT)/rt.json and rt.md and prints the
#                   table (tests/bench/rt_bench.py); then the wall-clock figures of the
#                   real-time tests, which make test does not assert (compute time and
#                   lateness of a goal taken at 1 kHz, the watchdog's FAULT and NO_STATE as
#                   heard, a relay stall's states and FAULT delay), BENCH_RT_FIGURE_ROUNDS
#                   rounds into $(BENCH_OUT)/rt_figures.json and rt_figures.md
#                   (tests/bench/rt_figures.py, with the project venv's $(PYTHON): make deps)
#
# Knobs: BENCH_RT_SECONDS (per run, 10), BENCH_RT_ROUNDS (alternations, 6: 60 s of each
# program per setting), BENCH_RT_CPU (the loop's CPU, 1), BENCH_RT_SPIN (comma list of
# --spin-us settings, 0,50), BENCH_RT_ARGS. About 4 minutes with the defaults.
# Run it at nice 0 on a quiet machine where possible: the loops are SCHED_FIFO, but the
# rest of the machine's load shows in the figures (the script records it).
BENCH_RT_SECONDS ?= 10
BENCH_RT_ROUNDS  ?= 6
BENCH_RT_CPU     ?= 1
BENCH_RT_SPIN    ?= 0,50
BENCH_RT_ARGS    ?=
BENCH_RT_FIGURE_ROUNDS ?= 3
RT_PROBE         := $(BIN)/sbms-rt-probe

$(OBJ)/tests/bench/rt_probe.o: tests/bench/rt_probe.c
	$(call compile,$(HOST_CFLAGS))

$(RT_PROBE): $(OBJ)/tests/bench/rt_probe.o $(PLATFORM_LIB)
	$(call link,,$(PLATFORM_LDLIBS))

.PHONY: bench-rt
bench-rt: $(RT_PROBE) $(SBMS_CONTROLLER) $(SBMS_PLANT) $(SBMS_LCM_LOG) $(SBMS_FAULT_RELAY) $(LCM_PY_STAMP)
	$(Q)PYTHONPATH=tools $(PYTHON3) tests/bench/rt_bench.py --bin-dir $(BIN) --out $(BENCH_OUT) \
	    --seconds $(BENCH_RT_SECONDS) --rounds $(BENCH_RT_ROUNDS) --cpu $(BENCH_RT_CPU) \
	    --spin-us $(BENCH_RT_SPIN) $(BENCH_RT_ARGS)
	$(Q)PYTHONPATH=tools $(PYTHON) tests/bench/rt_figures.py --out $(BENCH_OUT) --rounds $(BENCH_RT_FIGURE_ROUNDS)

ALL_TARGETS += $(RT_PROBE)
ALL_OBJS    += $(OBJ)/tests/bench/rt_probe.o
