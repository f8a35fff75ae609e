# mk/soak.mk: `make soak`, the long runs (not part of `make test`); tools/sbms_tools/soak.py.
#
#   make soak                      both, full length: SOAK_SIM_S=3600 simulated seconds
#                                  in-process, then SOAK_REAL_S=600 wall seconds over UDP
#   make soak-sim  SOAK_SIM_S=60   sbms-sil --scenario with a generated fault schedule and
#                                  goals (seed SOAK_SEED): memory, descriptors, torques, FAULTs
#   make soak-real SOAK_REAL_S=30  sil --mode realtime --faults at 1 kHz, 1 % loss and 0.5 ms
#                                  jitter on the state channel through sbms-fault-relay
#
# Results: runs/soak-sim-<S>s/soak.json, runs/soak-real-<S>s/soak.json (and the run files).

SOAK_SIM_S  ?= 3600
SOAK_REAL_S ?= 600
SOAK_SEED   ?= 1
SOAK_PY = SBMS_BIN_DIR=$(abspath $(BIN)) PYTHONPATH=tools:$(LCM_PY_DIR) $(PYTHON) -m sbms_tools.soak

.PHONY: soak soak-sim soak-real
soak: soak-sim soak-real

soak-sim: deps
	$(Q)$(MAKE) --no-print-directory sil-bins
	$(Q)$(SOAK_PY) sim --duration '$(SOAK_SIM_S)' --seed '$(SOAK_SEED)' --out runs/soak-sim-$(SOAK_SIM_S)s

soak-real: deps
	$(Q)$(MAKE) --no-print-directory sil-bins
	$(Q)$(SOAK_PY) real --duration '$(SOAK_REAL_S)' --seed '$(SOAK_SEED)' --out runs/soak-real-$(SOAK_REAL_S)s
