# mk/trace.mk: `make trace`, the requirements trace (tools/sbms_tools/trace.py): every
# requirement of docs/requirements.md has a test (or an analysis or inspection record),
# every test (tests/test_*.c, tests/fuzz/fuzz_*.c, tools/tests/test_*.py,
# tests/scenarios/*.json) names at least one requirement that exists. A gap is one line
# naming the file, line and test; the matrix goes to $(TRACE_DIR)/matrix.md and
# matrix.json. A prerequisite of `make check` (it takes well under a second).

TRACE_DIR := $(BUILD_DIR)/trace

.PHONY: trace

trace:
	$(call msg,TRACE,docs/requirements.md <-> tests ($(TRACE_DIR)/matrix.md))
	$(Q)PYTHONPATH=tools $(PYTHON) -m sbms_tools.trace --md $(TRACE_DIR)/matrix.md \
	    --json $(TRACE_DIR)/matrix.json

check: trace
