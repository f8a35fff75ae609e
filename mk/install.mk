# mk/install.mk: `make install`, the core as a library for other builds, and sbms-eval.
#
#   make install PREFIX=/opt/sbms DESTDIR=/tmp/stage
#
# Installs into $(DESTDIR)$(PREFIX):
#   lib/libsbms.a               the core (firmware/src), sbms_real = double
#   lib/libsbms_float.a         the core compiled with -DSBMS_REAL_FLOAT (the build tree's
#                               $(CORE_FLOAT_LIB); not the build tree's libsbms_float.a,
#                               which also holds the float JSON loader for the apps)
#   include/sbms/*.h            the public headers (firmware/include/sbms)
#   lib/pkgconfig/sbms.pc       pkg-config: Cflags -I..., Libs -lsbms, Libs.private -lm
#   lib/pkgconfig/sbms-float.pc the same for -lsbms_float, with Cflags -DSBMS_REAL_FLOAT
#   lib/cmake/sbms/             sbmsConfig.cmake, sbmsConfigVersion.cmake: find_package(sbms
#                               CONFIG) gives sbms::core and sbms::core_float (the latter
#                               with INTERFACE_COMPILE_DEFINITIONS SBMS_REAL_FLOAT)
#   bin/sbms-eval               the core as a command (docs/design.md#5-sbms-eval-the-core-as-a-command)
# Both libraries are static and need only libm (link with `pkg-config --static --libs`).
# The .pc files hold $(PREFIX) (not DESTDIR): for a staged tree, PKG_CONFIG_SYSROOT_DIR
# does the rest. The CMake files find everything relative to themselves.
# tests/consumer/run.sh builds a consumer against a staged install both ways
# (make test-install, part of make check).

PREFIX       ?= /usr/local
DESTDIR      ?=
BINDIR       ?= $(PREFIX)/bin
LIBDIR       ?= $(PREFIX)/lib
INCLUDEDIR   ?= $(PREFIX)/include
PKGCONFIGDIR ?= $(LIBDIR)/pkgconfig
CMAKEDIR     ?= $(LIBDIR)/cmake/sbms
INSTALL      ?= install

SBMS_VERSION := 0.1.0

CORE_HEADERS := $(sort $(wildcard firmware/include/sbms/*.h))

# the float core alone, from the float objects of mk/float_app.mk
CORE_FLOAT_LIB  := $(LIB)/libsbms_core_float.a
CORE_FLOAT_OBJS := $(CORE_SRCS:%.c=$(FLOAT_APP_OBJ)/%.o)

$(CORE_FLOAT_LIB): $(CORE_FLOAT_OBJS)
	$(archive)

# pointer size of the target, for the CMake version check
SIZEOF_VOID_P = $(shell echo __SIZEOF_POINTER__ | $(CC) -E -P - 2>/dev/null | tail -n 1)

# $(call pc-subst,NAME,LIBNAME,PRECISION,REAL,CFLAGS): sed for mk/pkg/sbms.pc.in
pc-subst = sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@LIBDIR@|$(LIBDIR)|' -e 's|@INCLUDEDIR@|$(INCLUDEDIR)|' \
               -e 's|@PCNAME@|$(1)|' -e 's|@LIBNAME@|$(2)|' -e 's|@PRECISION@|$(3)|' -e 's|@REAL@|$(4)|' \
               -e 's|@CFLAGS@|$(5)|' -e 's|@VERSION@|$(SBMS_VERSION)|' mk/pkg/sbms.pc.in

.PHONY: install test-install

install: $(CORE_LIB) $(CORE_FLOAT_LIB) $(SBMS_EVAL)
	$(call msg,INSTALL,$(DESTDIR)$(PREFIX))
	$(Q)$(INSTALL) -d '$(DESTDIR)$(BINDIR)' '$(DESTDIR)$(LIBDIR)' '$(DESTDIR)$(INCLUDEDIR)/sbms' \
	    '$(DESTDIR)$(PKGCONFIGDIR)' '$(DESTDIR)$(CMAKEDIR)'
	$(Q)$(INSTALL) -m 0644 $(CORE_LIB) '$(DESTDIR)$(LIBDIR)/libsbms.a'
	$(Q)$(INSTALL) -m 0644 $(CORE_FLOAT_LIB) '$(DESTDIR)$(LIBDIR)/libsbms_float.a'
	$(Q)$(INSTALL) -m 0644 $(CORE_HEADERS) '$(DESTDIR)$(INCLUDEDIR)/sbms/'
	$(Q)$(INSTALL) -m 0755 $(SBMS_EVAL) '$(DESTDIR)$(BINDIR)/'
	$(Q)$(call pc-subst,sbms,sbms,double,double,) > '$(DESTDIR)$(PKGCONFIGDIR)/sbms.pc'
	$(Q)$(call pc-subst,sbms-float,sbms_float,float,float, -DSBMS_REAL_FLOAT) \
	    > '$(DESTDIR)$(PKGCONFIGDIR)/sbms-float.pc'
	$(Q)rel_inc=$$(realpath -m --relative-to='$(CMAKEDIR)' '$(INCLUDEDIR)') && \
	    rel_lib=$$(realpath -m --relative-to='$(CMAKEDIR)' '$(LIBDIR)') && \
	    sed -e "s|@REL_INCLUDEDIR@|$$rel_inc|" -e "s|@REL_LIBDIR@|$$rel_lib|" \
	        mk/pkg/sbmsConfig.cmake.in > '$(DESTDIR)$(CMAKEDIR)/sbmsConfig.cmake'
	$(Q)size='$(SIZEOF_VOID_P)' && [ -n "$$size" ] || { echo "make install: cannot tell the pointer size of $(CC)" >&2; exit 1; }; \
	    sed -e 's|@VERSION@|$(SBMS_VERSION)|' -e "s|@SIZEOF_VOID_P@|$$size|" \
	        mk/pkg/sbmsConfigVersion.cmake.in > '$(DESTDIR)$(CMAKEDIR)/sbmsConfigVersion.cmake'
	$(Q)chmod 0644 '$(DESTDIR)$(PKGCONFIGDIR)'/sbms*.pc '$(DESTDIR)$(CMAKEDIR)'/sbms*.cmake

# A staged install (DESTDIR below the build tree) and a consumer built against it with
# pkg-config + make and with CMake, each in double and float, checked against sbms-eval.
TEST_INSTALL_DIR := $(BUILD_DIR)/test-install

test-install: $(CORE_LIB) $(CORE_FLOAT_LIB) $(SBMS_EVAL)
	$(Q)rm -rf '$(TEST_INSTALL_DIR)'
	$(Q)$(MAKE) --no-print-directory install DESTDIR='$(abspath $(TEST_INSTALL_DIR))/stage' \
	    PREFIX=/opt/sbms BINDIR=/opt/sbms/bin LIBDIR=/opt/sbms/lib INCLUDEDIR=/opt/sbms/include \
	    PKGCONFIGDIR=/opt/sbms/lib/pkgconfig CMAKEDIR=/opt/sbms/lib/cmake/sbms
	$(Q)MODEL_C='$(MODEL_C)' bash tests/consumer/run.sh '$(abspath $(TEST_INSTALL_DIR))' /opt/sbms '$(SBMS_EVAL)'

check: test-install

ALL_TARGETS += $(CORE_FLOAT_LIB)
