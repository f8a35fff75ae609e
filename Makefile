# sbms: top-level build (GNU make >= 4).
#
#   make deps      Debian packages and the Python venv (.venv/); a no-op when present
#   make           libsbms and the host programs, in build/host/
#   make test      deps + build + every test (CMocka programs, then pytest in tools/)
#   make check     build + every test, without the deps step (make tests: build only)
#   make install   core libraries (double, float), headers, .pc files, CMake package, sbms-eval
#                  into $(DESTDIR)$(PREFIX)
#   make test-fresh  make test and make sil in a pristine Debian 12 root (root, mmdebstrap)
#   make coverage  line and branch coverage (build/coverage/index.html), floors checked
#   make fuzz FUZZ_SECONDS=N  every libFuzzer target for N s each (mk/fuzz.mk, build/fuzz/)
#   make campaign  a Monte Carlo dispersion campaign of SIL runs on Dask (mk/campaign.mk)
#   make flood     1e6 malformed LCM packets per channel into a real-time SIL (mk/flood.mk)
#   make clean     remove build/
#   make V=1       show the full commands (make help: this list)
#
# Layout of a build tree ($(BUILD_DIR), build/host by default):
#   obj/<source path>.o     objects (+ .d dependency files), one tree per source dir
#   lib/libsbms.a           the firmware core (firmware/src/*.c), libm only
#   lib/libsbms_platform.a  the nodes' platform layer (firmware/platform/*.c)
#   lib/libsbms_host.a      sbms-eval's support (tools/host/*.c except programs)
#   bin/                    host programs (sbms-eval)
#   tests/                  test programs, built with the sanitizers, and their own
#                           objects (tests/obj/) and libraries (tests/lib/)
#
# The rules live in mk/*.mk, one fragment per concern; see mk/README.md for how to add a
# source directory, a program, a test, or a whole new target.

.DEFAULT_GOAL := all

include mk/config.mk
include mk/core.mk
include mk/platform.mk
include mk/host.mk
# fragments kept beside the code they build, in dependency order (LCM types first);
# one that is not there yet is skipped
include $(wildcard lcm_types/lcm.mk sim/sim.mk firmware/app/app.mk sim/harness.mk tools/ground/ground.mk)
# the controller node in single precision (bin/sbms-controller-float)
include mk/float_app.mk
include mk/model_c.mk
include mk/fuzz.mk
include mk/tests.mk
include mk/faults.mk
include mk/deps.mk
include mk/coverage.mk
include mk/trace.mk
include mk/install.mk
include mk/report.mk
include mk/bench.mk
include mk/fresh.mk
include $(wildcard mk/soak.mk)
include mk/campaign.mk
include mk/flood.mk
# platform and proof targets (make proofs, cross, test-cross, mcu)
include mk/proofs.mk
include mk/cross.mk
include mk/mcu.mk

.PHONY: all clean help report

all: $(ALL_TARGETS)

clean:
	$(call msg,CLEAN,build)
	$(Q)rm -rf build

help:
	@sed -n '3,13s/^#   //p' Makefile

# compiler-generated header dependencies of every object built above
-include $(ALL_OBJS:.o=.d)
