# mk/faults.mk: `make faults`, the fault matrix (in `make check`, hence `make test`).
#
# Every scenario of tests/scenarios/*.json runs in-process through bin/sbms-sil --scenario
# (a discrete-event co-simulation on simulated time, sim/fault.h, sim/fault_net.h) and is
# checked by tools/sbms_tools/faults.py against its `expect` assertions and the invariants
# of every run; the table goes to $(FAULTS_DIR)/matrix.md and matrix.json. Each scenario is
# run a second time (same seed: same state and command hashes) and, if it has random
# faults, with another seed (different hashes).

FAULTS_DIR       := $(BUILD_DIR)/faults
FAULTS_SCENARIOS := $(sort $(wildcard tests/scenarios/*.json))

.PHONY: faults

faults: $(SBMS_SIL) $(LCM_PY_STAMP)
	$(call msg,FAULTS,$(FAULTS_DIR)/matrix.md)
	$(Q)cd tools && SBMS_BIN_DIR=$(abspath $(BIN)) SBMS_GEN_PY=$(abspath $(LCM_PY_DIR)) \
	    $(abspath $(PYTHON)) -m sbms_tools.faults --scenarios $(abspath tests/scenarios) \
	    --out $(abspath $(FAULTS_DIR))

check: faults
