# mk/flood.mk: `make flood`, the full-size flood of malformed LCM packets into a running
# real-time SIL (tools/tests/test_flood.py, the flooder tools/sbms_tools/flood.py); not
# part of `make test`, which runs the same test with 2e4 packets per channel.
#
#   make flood [FLOOD_COUNT=1000000] [FLOOD_RATE=8000]
#                  FLOOD_COUNT packets into each of SBMS_STATE, SBMS_GOAL, SBMS_COMMAND, at
#                  FLOOD_RATE packets/s over the three (1e6: 375 s of flood, ~7 min in all;
#                  12000 lost 0.1 % in LCM's queues once, on a loaded host)
#
# Result: runs/flood-<COUNT>/flood.json (the report line and both runs' summaries).

FLOOD_COUNT ?= 1000000
FLOOD_RATE  ?= 8000

.PHONY: flood
flood: deps
	$(Q)$(MAKE) --no-print-directory sil-bins
	@mkdir -p runs/flood-$(FLOOD_COUNT)
	$(Q)SBMS_BIN_DIR=$(abspath $(BIN)) SBMS_FLOOD_COUNT='$(FLOOD_COUNT)' SBMS_FLOOD_RATE='$(FLOOD_RATE)' \
	    SBMS_FLOOD_REPORT=runs/flood-$(FLOOD_COUNT)/flood.json PYTHONPATH=tools:$(LCM_PY_DIR) \
	    $(PYTHON) -m pytest -q -s -p no:cacheprovider tools/tests/test_flood.py
