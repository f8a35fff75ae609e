# mk/deps.mk: `make deps`, the Debian packages and the project's Python venv.
#
# Idempotent: each package is checked with dpkg-query and only missing ones are installed
# (as root; otherwise the target fails and names them). The venv .venv/ uses Debian's
# python3 with --system-site-packages, so numpy, matplotlib and pytest come from Debian;
# PyPI supplies only what tools/requirements.txt pins. A stamp file makes a second run a
# no-op; editing the requirements (or this file) makes it run again.

# Every package a target of `make test` (build, CMocka, pytest, proofs, test-cross, mcu,
# test-install) or `make sil` / `make report` uses directly is named here: apt installs
# with --no-install-recommends, so nothing may come in only as a Recommends (libc6-dev is
# one of gcc's, libc6-dev-arm64-cross one of the cross gcc's). Named although something
# else pulls them in today: util-linux (unshare: every SIL run), binutils (nm: the proofs),
# python3 (/usr/bin/python3: proofs, the model generator), ca-certificates (pip over HTTPS).
# Fuzzing (mk/fuzz.mk, in make check): clang alone cannot link -fsanitize=fuzzer or
# -fsanitize=address here; libclang-rt-14-dev has the libFuzzer and sanitizer runtimes.
# qemu-system-arm (Debian 12's QEMU 7.2: the MPS2 boards mps2-an500, Cortex-M7, and
# mps2-an386, Cortex-M4, with semihosting and -icount) runs the MCU self-test of
# tools/tests/test_mcu_qemu.py; it ships no TCG plugins, so the self-test counts
# instructions with SysTick under -icount shift=0.
# The URDF importer parses with python3-defusedxml (no entity expansion, no external
# references); its property-based tests use python3-hypothesis. `make coverage` reports
# with gcovr (it runs gcc's gcov, which comes with gcc). Monte Carlo campaigns
# (tools/sbms_tools/campaign.py) run on Dask: python3-dask and python3-distributed (the
# scheduler and worker programs too: python3 -m distributed.cli.dask_scheduler / _worker);
# their results are Parquet files written with pyarrow, pinned in tools/requirements.txt.
# `make bench` has its own list (mk/bench.mk), `make test-fresh` too (mk/fresh.mk).
# .ci/run runs make test while stress-ng (`stress-ng --cpu $(nproc)`) loads every CPU: the
# proof that no test depends on the host's load (docs/requirements.md, SBMS-QA-008).
# strace shows the system calls of sbms-goal's crash-safe counter write
# (tools/tests/test_ground_goal_counter.py).
DEB_PACKAGES := gcc libc6-dev binutils make pkg-config cmake libcmocka-dev libcjson-dev \
                liblcm-dev liblcm-bin python3 python3-numpy python3-matplotlib python3-pytest \
                python3-venv python3-pip ca-certificates clang cppcheck util-linux iproute2 \
                libsodium-dev gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user \
                gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm \
                libclang-rt-14-dev python3-defusedxml python3-hypothesis python3-pil gcovr \
                python3-dask python3-distributed stress-ng strace

VENV          := .venv
VENV_PYTHON   := $(VENV)/bin/python
SYSTEM_PYTHON := /usr/bin/python3
REQUIREMENTS  := tools/requirements.txt
DEPS_STAMP    := $(VENV)/.sbms-deps.stamp

# the Python that runs the project's tools and tests
PYTHON := $(VENV_PYTHON)

.PHONY: deps deps-debian

deps: $(DEPS_STAMP)
	@:

$(DEPS_STAMP): $(REQUIREMENTS) mk/deps.mk
	$(Q)$(MAKE) --no-print-directory deps-debian
	$(call msg,VENV,$(VENV))
	$(Q)if ! $(VENV_PYTHON) -c 'import sys' >/dev/null 2>&1 || \
	       ! grep -q '^include-system-site-packages = true' $(VENV)/pyvenv.cfg; then \
	    rm -rf $(VENV) && $(SYSTEM_PYTHON) -m venv --system-site-packages $(VENV); \
	fi
	$(call msg,PIP,$(REQUIREMENTS))
	$(Q)$(VENV_PYTHON) -m pip install --disable-pip-version-check --no-input -q \
	    -r $(REQUIREMENTS)
	$(Q)$(VENV_PYTHON) -c 'import lcm, numpy, matplotlib, defusedxml, hypothesis, PIL, dask, distributed, pyarrow' || { \
	    echo "make deps: the venv cannot import lcm, numpy, matplotlib, defusedxml," \
	         "hypothesis, PIL (python3-pil), dask, distributed and pyarrow" >&2; exit 1; }
	$(Q)$(call write_campaign_wrapper,$(VENV)/bin/sbms-campaign)
	@touch $@

# .venv/bin/sbms-campaign, the stand-in for a console-script entry point: `main()` only
# under the `__main__` guard, since Dask's nanny starts its workers with multiprocessing's
# spawn, which imports the main module again in each child (without the guard every worker
# would start a campaign of its own). `make campaign-wrapper CAMPAIGN_WRAPPER=FILE` writes
# the same file elsewhere (tools/tests/test_campaign_wrapper.py).
define write_campaign_wrapper
printf '%s\n' '#!$(abspath $(VENV_PYTHON))' \
    '# sbms-campaign: made by make deps (mk/deps.mk); python -m sbms_tools.campaign' \
    'import sys' 'sys.path.insert(0, "$(abspath tools)")' \
    'from sbms_tools.campaign import main' '' \
    'if __name__ == "__main__":' '    sys.exit(main())' > $(1) && chmod 755 $(1)
endef

CAMPAIGN_WRAPPER ?=
.PHONY: campaign-wrapper
campaign-wrapper:
	$(if $(strip $(CAMPAIGN_WRAPPER)),,$(error campaign-wrapper: set CAMPAIGN_WRAPPER=FILE))
	$(Q)$(call write_campaign_wrapper,$(CAMPAIGN_WRAPPER))

# checks every package; installs the missing ones
deps-debian:
	$(call msg,DPKG,$(words $(DEB_PACKAGES)) Debian packages)
	$(Q)command -v dpkg-query >/dev/null || { \
	    echo "make deps: dpkg-query not found; this needs Debian 12 (or install by hand:" \
	         "$(DEB_PACKAGES))" >&2; exit 1; }; \
	missing=; \
	for p in $(DEB_PACKAGES); do \
	    dpkg-query -W -f='$${Status}' "$$p" 2>/dev/null | grep -q 'install ok installed' \
	        || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	    if [ "$$(id -u)" -ne 0 ]; then \
	        echo "make deps: missing Debian packages:$$missing" >&2; \
	        echo "make deps: run it as root (sudo make deps) or install them by hand" >&2; \
	        exit 1; \
	    fi; \
	    echo "make deps: installing:$$missing"; \
	    apt-get update && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $$missing; \
	fi
