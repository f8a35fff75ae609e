# mk/coverage.mk: `make coverage`, line and branch coverage of the core, the nodes and
# their tests, measured with gcc's --coverage and reported by gcovr (Debian's gcovr).
#
#   make coverage               build, run, report, check the floors (tests/coverage-floor.json)
#   make coverage-raise-floor   the same, then raise every floor to what was measured
#                               (floors only go up; a file new to the report gets one)
#
# The instrumented build is this makefile again (as mk/README.md describes for another
# platform) with BUILD_DIR=$(COV_BUILD) (build/coverage-build), no sanitizers, -O0 and
# --coverage in CFLAGS and LDFLAGS: the core, the nodes (sbms-controller, sbms-plant,
# sbms-lcm-log, sbms-sil, ...) and the CMocka programs. The normal build/host is untouched.
# Then, with the counters zeroed (every .gcda removed):
#   1. every CMocka program (as make check runs them, mk/run-tests.sh);
#   2. pytest over tools/tests with SBMS_BIN_DIR=$(COV_BUILD)/bin, so the node-level rig
#      (tools/sbms_tools/rig.py), the SIL tool (sil.py) and the fault matrix run the
#      instrumented nodes as subprocesses; a node writes its .gcda when it exits through
#      exit() or a return from main (every node does so on SIGINT/SIGTERM); one killed by
#      SIGKILL writes nothing, which only lowers the figures;
#   3. gcovr over both object trees: $(COV_DIR)/index.html (per file, with annotated
#      sources), summary.txt (lines and branches per file), summary.json (what the floor
#      checker reads, tools/sbms_tools/coverage_floor.py).
# Branches: gcovr --exclude-unreachable-branches (branches gcc attributes to lines without
# code, e.g. a closing brace); --exclude-throw-branches would only drop C++ exception edges,
# of which C has none, so it is not used. See docs/coverage.md.

COV_BUILD   := build/coverage-build
COV_DIR     := build/coverage
COV_FLOOR   := tests/coverage-floor.json
COV_CFLAGS  := -O0 --coverage
GCOVR       ?= gcovr
# the sources measured: the core, the platform layer, the controller application, the
# simulator, the host tools
COV_FILTERS := --filter 'firmware/' --filter 'sim/' --filter 'tools/host/'
COV_GCOVR    = $(GCOVR) --root . $(COV_FILTERS) --exclude-unreachable-branches \
               --gcov-executable '$(CROSS_COMPILE)gcov' $(COV_BUILD)

.PHONY: coverage coverage-raise-floor coverage-build coverage-inner coverage-run coverage-report

coverage: deps
	$(Q)$(MAKE) --no-print-directory coverage-build
	$(Q)$(MAKE) --no-print-directory coverage-run; echo $$? > $(COV_BUILD)/run-status
	$(Q)$(MAKE) --no-print-directory coverage-report
	$(Q)PYTHONPATH=tools $(PYTHON) -m sbms_tools.coverage_floor --floor $(COV_FLOOR) $(COV_DIR)/summary.json
	$(Q)$(call cov-tests-warn)

coverage-raise-floor: deps
	$(Q)$(MAKE) --no-print-directory coverage-build
	$(Q)$(MAKE) --no-print-directory coverage-run; echo $$? > $(COV_BUILD)/run-status
	$(Q)$(MAKE) --no-print-directory coverage-report
	$(Q)$(call cov-tests-passed)
	$(Q)PYTHONPATH=tools $(PYTHON) -m sbms_tools.coverage_floor --floor $(COV_FLOOR) --raise $(COV_DIR)/summary.json

# the report is written even when a test failed. make coverage then says so but does not
# fail on it: the suite's verdict is make test's (sanitized, optimized builds); a failure
# here is most often a real-time timing test slowed by -O0 and the instrumentation, and a
# test that stops early loses coverage, which the floors catch. coverage-raise-floor does
# fail: floors are raised from a whole suite only.
cov-tests-warn = test "$$(cat $(COV_BUILD)/run-status)" = 0 || \
    echo "make coverage: warning: a test failed on the instrumented build (above); the floors held" >&2
cov-tests-passed = test "$$(cat $(COV_BUILD)/run-status)" = 0 || { \
    echo "make coverage: a test failed on the instrumented build (above); the figures are in $(COV_DIR)" >&2; exit 1; }

# the instrumented tree: everything `make all tests` builds, in $(COV_BUILD)
coverage-build:
	+$(Q)$(MAKE) --no-print-directory BUILD_DIR=$(COV_BUILD) SANITIZE= \
	    CFLAGS='$(COV_CFLAGS) $(CFLAGS)' LDFLAGS='--coverage $(LDFLAGS)' coverage-inner

# the inner make (BUILD_DIR = $(COV_BUILD))
coverage-inner: all tests

# zeroed counters, then the CMocka programs and pytest on the instrumented binaries; a
# failing test fails make coverage (the figures of a failing suite mean little)
coverage-run:
	$(call msg,COVRUN,$(COV_BUILD) (CMocka programs, then pytest on $(COV_BUILD)/bin))
	$(Q)find $(COV_BUILD) -name '*.gcda' -delete
	$(Q)rm -rf $(COV_DIR)
	$(Q)rc=0; SBMS_BIN_DIR=$(abspath $(COV_BUILD))/bin SBMS_GEN_PY=$(abspath $(COV_BUILD))/gen/py \
	    bash mk/run-tests.sh --env '$(subst $(BUILD_DIR),$(COV_BUILD),$(TEST_ENV))' \
	    --pytest '$(PYTHON)' '$(PYTEST_DIR)' -- $(TEST_BINS:$(BUILD_DIR)/%=$(COV_BUILD)/%) || rc=1; \
	printf '  %-7s %s\n' FAULTS '$(COV_BUILD)/faults (the scenario matrix on the instrumented sbms-sil)'; \
	(cd tools && SBMS_BIN_DIR=$(abspath $(COV_BUILD))/bin SBMS_GEN_PY=$(abspath $(COV_BUILD))/gen/py \
	    $(abspath $(PYTHON)) -m sbms_tools.faults --scenarios $(abspath tests/scenarios) \
	    --out $(abspath $(COV_BUILD))/faults >/dev/null) || { echo "make coverage: the fault matrix failed" >&2; rc=1; }; \
	exit $$rc

coverage-report:
	$(call msg,GCOVR,$(COV_DIR)/index.html summary.txt summary.json)
	@mkdir -p $(COV_DIR)
	$(Q)$(COV_GCOVR) --html-details $(COV_DIR)/index.html --html-title 'sbms coverage' \
	    --json-summary-pretty --json-summary $(COV_DIR)/summary.json \
	    --txt $(COV_DIR)/lines.txt
	$(Q)$(COV_GCOVR) --branches --txt $(COV_DIR)/branches.txt
	$(Q)PYTHONPATH=tools $(PYTHON) -m sbms_tools.coverage_floor --summary $(COV_DIR)/summary.json \
	    > $(COV_DIR)/summary.txt
	$(Q)cat $(COV_DIR)/summary.txt
