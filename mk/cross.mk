# mk/cross.mk: the aarch64 Linux build and its test run under qemu-user.
#
#   make cross        the core, its CMocka programs and (when firmware/app is there) the
#                     controller node and sbms-sil, for aarch64, into build/aarch64/
#   make test-cross   the core's CMocka suite under qemu-aarch64, then sbms-sil end to
#                     end (plant, controller, LCM over memq://) under qemu
#   make sysroot-aarch64   just the target libraries (below)
#
#   CROSS_COMPILE     toolchain prefix for this target (default aarch64-linux-gnu-)
#   QEMU_AARCH64      the emulator (default qemu-aarch64)
#
# Target libraries: libcmocka, libcjson, liblcm and glib (with what they link) come from
# Debian's arm64 packages, fetched with `apt-get download` and unpacked with `dpkg -x` into
# build/aarch64/sysroot. Nothing arm64 is installed and dpkg's architecture list is left
# alone: apt is told about arm64 for these commands only (-o APT::Architectures), and its
# arm64 package lists are fetched (apt-get update) only when a download fails without them.
# The .debs stay in build/aarch64/debs, so a second run is offline. The toolchain's own
# libc links the programs; the unpacked libc6 is what they load at run time under qemu
# (-L build/aarch64/sysroot), so the sysroot is complete by itself.
#
# The build itself is this same makefile again with BUILD_DIR=build/aarch64, the cross
# CROSS_COMPILE, no sanitizers (ASan does not run under qemu-user), and -isystem/-L/-rpath-link
# into the sysroot (no --sysroot: the toolchain keeps its own libc and headers; -isystem
# so that the libraries' headers are system headers, as /usr/include is on the host).
# Needs mk/config.mk, mk/core.mk and mk/tests.mk included before it.

AARCH64_DIR     := build/aarch64
AARCH64_SYSROOT := $(AARCH64_DIR)/sysroot
AARCH64_DEBS    := $(AARCH64_DIR)/debs
AARCH64_STAMP   := $(AARCH64_SYSROOT)/.sbms-sysroot
AARCH64_LIBDIRS := $(AARCH64_SYSROOT)/usr/lib/aarch64-linux-gnu $(AARCH64_SYSROOT)/lib/aarch64-linux-gnu

# an explicit CROSS_COMPILE (command line or environment) wins; otherwise aarch64
AARCH64_CROSS := $(if $(filter command% environment%,$(origin CROSS_COMPILE)),$(CROSS_COMPILE),aarch64-linux-gnu-)
QEMU_AARCH64  ?= qemu-aarch64
AARCH64_RUN   := $(QEMU_AARCH64) -L $(AARCH64_SYSROOT)

# the arm64 packages: run-time libraries (and what they need at run time, libc6
# included) plus the -dev packages for headers and the unversioned .so links
AARCH64_PKGS := libc6 libgcc-s1 libcmocka0 libcmocka-dev libcjson1 libcjson-dev \
                liblcm1 liblcm-dev libglib2.0-0 libpcre2-8-0 libffi8 libmount1 libblkid1 \
                libselinux1 zlib1g libsodium23 libsodium-dev
AARCH64_APT   = apt-get -q -o APT::Architectures::=$(shell dpkg --print-architecture 2>/dev/null || echo amd64) \
                -o APT::Architectures::=arm64

# the core's CMocka programs (the modules of firmware/src), when their sources exist, and
# (when firmware/app has the controller's I/O) the no-allocation check of the lockstep
# loop; the loader's and sbms-eval's tests stay on the host (sbms-eval is run as a subprocess)
AARCH64_TESTS := $(filter $(TESTS),test_la test_model test_kin test_dyn test_jac test_manip \
                                   test_traj test_ctrl test_float \
                                   $(if $(wildcard firmware/app/controller_io.c),test_controller_alloc))
# the controller node and the in-process runner, when firmware/app has them
AARCH64_APPS  := $(if $(wildcard firmware/app/controller_node.c),sbms-controller) \
                 $(if $(wildcard sim/sil_inproc.c),sbms-sil)

# the end-to-end run: the paper's goal on table1, 3 s at 1 kHz, both nodes on memq://;
# the same run on the host gives the hashes to compare with
AARCH64_SIL_ARGS := --model models/table1.json --duration 3.5 --traj-duration 3 \
                    --goal 0.3,0.2,0.1,0.6,0.5,0.4 --transport memq

# variables of the inner make
AARCH64_MAKE := $(MAKE) --no-print-directory BUILD_DIR=$(AARCH64_DIR) \
    CROSS_COMPILE=$(AARCH64_CROSS) SANITIZE= TARGET_RUN='$(AARCH64_RUN)' \
    CPPFLAGS='-isystem $(AARCH64_SYSROOT)/usr/include $(CPPFLAGS)' \
    LDFLAGS='$(foreach d,$(AARCH64_LIBDIRS),-L$(d) -Wl,-rpath-link,$(d)) $(LDFLAGS)'

.PHONY: cross test-cross sysroot-aarch64 cross-inner test-cross-inner

sysroot-aarch64: $(AARCH64_STAMP)

$(AARCH64_STAMP): mk/cross.mk
	$(call msg,DEBS,$(AARCH64_DEBS) (arm64: $(words $(AARCH64_PKGS)) packages))
	@mkdir -p $(AARCH64_DEBS)
	$(Q)cd $(AARCH64_DEBS) && missing=; \
	for p in $(AARCH64_PKGS); do \
	    ls $${p}_*_arm64.deb >/dev/null 2>&1 || missing="$$missing $$p:arm64"; \
	done; \
	if [ -n "$$missing" ]; then \
	    echo "sysroot-aarch64: downloading$$missing"; \
	    $(AARCH64_APT) download $$missing 2>/dev/null || { \
	        $(AARCH64_APT) update >/dev/null && $(AARCH64_APT) download $$missing; } \
	    || { echo "sysroot-aarch64: apt-get download failed (needs Debian's arm64 archive)" >&2; exit 1; }; \
	fi
	$(call msg,DPKG-X,$(AARCH64_SYSROOT))
	$(Q)rm -rf $(AARCH64_SYSROOT) && mkdir -p $(AARCH64_SYSROOT) && \
	for p in $(AARCH64_PKGS); do \
	    dpkg -x $$(ls $(AARCH64_DEBS)/$${p}_*_arm64.deb | tail -n 1) $(AARCH64_SYSROOT) || exit 1; \
	done
	@touch $@

cross: $(AARCH64_STAMP)
	+$(Q)$(AARCH64_MAKE) cross-inner
	@echo 'cross: build/aarch64: $(notdir $(CORE_LIB)) $(AARCH64_TESTS) $(AARCH64_APPS)'

# run in the inner make (BUILD_DIR=build/aarch64): what `make cross` builds
cross-inner: $(CORE_LIB) $(AARCH64_TESTS:%=$(TST)/%) $(TEST_RUN_DEPS_CROSS) $(AARCH64_APPS:%=$(BIN)/%)

# test programs run through one wrapper each, so mk/run-tests.sh runs and counts them as
# on the host
AARCH64_WRAP := $(AARCH64_DIR)/qemu
test-cross: cross $(if $(filter sbms-sil,$(AARCH64_APPS)),$(BIN)/sbms-sil)
	$(Q)rm -rf $(AARCH64_WRAP) && mkdir -p $(AARCH64_WRAP) && \
	for t in $(AARCH64_TESTS); do \
	    printf '#!/bin/sh\nexec $(AARCH64_RUN) $(AARCH64_DIR)/tests/%s "$$@"\n' $$t > $(AARCH64_WRAP)/$$t && \
	    chmod +x $(AARCH64_WRAP)/$$t || exit 1; \
	done
	@echo 'test-cross: $(words $(AARCH64_TESTS)) CMocka programs under $(AARCH64_RUN)'
	+$(Q)$(AARCH64_MAKE) test-cross-inner
	$(Q)bash mk/run-tests.sh -- $(AARCH64_TESTS:%=$(AARCH64_WRAP)/%)
ifneq ($(filter sbms-sil,$(AARCH64_APPS)),)
	@echo 'test-cross: sbms-sil end to end under qemu (plant + controller over LCM memq://)'
	$(Q)$(AARCH64_RUN) $(AARCH64_DIR)/bin/sbms-sil $(AARCH64_SIL_ARGS) > $(AARCH64_DIR)/sil-memq.json
	$(Q)$(BIN)/sbms-sil $(AARCH64_SIL_ARGS) > $(AARCH64_DIR)/sil-memq-host.json
	$(Q)$(PYTHON3) tests/proofs/check_sil.py $(AARCH64_DIR)/sil-memq.json \
	    --compare $(AARCH64_DIR)/sil-memq-host.json
endif

# run in the inner make: whatever the test programs read at run time
test-cross-inner: $(TEST_RUN_DEPS_CROSS)

# `make test` (through check) covers the aarch64 suite wherever the cross toolchain and
# qemu are installed, as `make deps` does
ifneq ($(and $(shell command -v $(AARCH64_CROSS)gcc 2>/dev/null),$(shell command -v $(QEMU_AARCH64) 2>/dev/null)),)
check: test-cross
endif
