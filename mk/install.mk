# mk/install.mk: `make install` of the core library, its headers and sbms-eval.
#   make install PREFIX=/opt/sbms DESTDIR=/tmp/stage

PREFIX     ?= /usr/local
DESTDIR    ?=
BINDIR     ?= $(PREFIX)/bin
LIBDIR     ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include
INSTALL    ?= install

CORE_HEADERS := $(sort $(wildcard firmware/include/sbms/*.h))

.PHONY: install

install: $(CORE_LIB) $(SBMS_EVAL)
	$(call msg,INSTALL,$(DESTDIR)$(PREFIX))
	$(Q)$(INSTALL) -d '$(DESTDIR)$(BINDIR)' '$(DESTDIR)$(LIBDIR)' '$(DESTDIR)$(INCLUDEDIR)/sbms'
	$(Q)$(INSTALL) -m 0644 $(CORE_LIB) '$(DESTDIR)$(LIBDIR)/'
	$(Q)$(INSTALL) -m 0644 $(CORE_HEADERS) '$(DESTDIR)$(INCLUDEDIR)/sbms/'
	$(Q)$(INSTALL) -m 0755 $(SBMS_EVAL) '$(DESTDIR)$(BINDIR)/'
