# mk/report.mk: `make report`, the validation report (tools/sbms_tools/report.py).
#
#   make report [REPORT_SAMPLES=2000] [REPORT_GRID=73] [REPORT_DIR=build/report]
#               [REPORT_SIL=fresh|latest|off|<run dir>] [REPORT_DOCS=docs] [REPORT_ARGS=..]
#
# Writes $(REPORT_DIR)/report.md, report.html, results.json and the PNG figures. The
# paper's analyses run on the firmware core through $(SBMS_EVAL); the comparison with the
# reference model uses REPORT_SAMPLES random samples per model in models/*.json.
#
# SIL section: with REPORT_SIL=fresh (the default) and the SIL tool present
# (tools/sbms_tools/sil.py, `make sil`), a fresh lockstep run goes to
# runs/$(REPORT_SIL_NAME)/ first; if that run fails, the report says so and is still written.
# latest: the newest runs/*/ with a summary.json; off: no SIL section; otherwise the value is
# the run directory to include. Without the SIL tool, `fresh` falls back to `latest`.
# REPORT_DOCS=docs also copies the key figures into docs/ (the repository page).

REPORT_DIR      ?= build/report
REPORT_SAMPLES  ?= 2000
REPORT_GRID     ?= 73
REPORT_SIL      ?= fresh
REPORT_SIL_NAME ?= report-lockstep
REPORT_DOCS     ?=
REPORT_ARGS     ?=

REPORT_PY  = PYTHONPATH=tools $(PYTHON) -m sbms_tools.report
REPORT_CLI = --eval '$(SBMS_EVAL)' --out '$(REPORT_DIR)' --samples '$(REPORT_SAMPLES)' \
             --grid '$(REPORT_GRID)' $(if $(strip $(REPORT_DOCS)),--docs '$(REPORT_DOCS)') \
             $(REPORT_ARGS)
HAVE_SIL_TOOL := $(wildcard tools/sbms_tools/sil.py)

.PHONY: report

report: deps
	$(Q)$(MAKE) --no-print-directory $(SBMS_EVAL)
ifeq ($(REPORT_SIL),fresh)
ifneq ($(HAVE_SIL_TOOL),)
	$(call msg,SIL,runs/$(REPORT_SIL_NAME) (lockstep run for the report))
	$(Q)rm -rf 'runs/$(REPORT_SIL_NAME)'
	$(Q)$(MAKE) --no-print-directory sil SIL_NAME='$(REPORT_SIL_NAME)' SIL_MODE=lockstep \
	    || echo "make report: the SIL run failed; the report says so" >&2
	$(call msg,REPORT,$(REPORT_DIR))
	$(Q)$(REPORT_PY) $(REPORT_CLI) --sil-run 'runs/$(REPORT_SIL_NAME)'
else
	$(call msg,REPORT,$(REPORT_DIR) (no SIL tool: newest SIL run if any))
	$(Q)$(REPORT_PY) $(REPORT_CLI)
endif
else ifeq ($(REPORT_SIL),latest)
	$(call msg,REPORT,$(REPORT_DIR))
	$(Q)$(REPORT_PY) $(REPORT_CLI)
else ifeq ($(REPORT_SIL),off)
	$(call msg,REPORT,$(REPORT_DIR))
	$(Q)$(REPORT_PY) $(REPORT_CLI) --no-sil
else
	$(call msg,REPORT,$(REPORT_DIR))
	$(Q)$(REPORT_PY) $(REPORT_CLI) --sil-run '$(REPORT_SIL)'
endif
