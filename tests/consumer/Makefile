# A consumer of the installed sbms core, built with pkg-config (tests/consumer/run.sh):
#   make -f tests/consumer/Makefile OUT=DIR MODEL_C=model.c PKG=sbms|sbms-float
# with PKG_CONFIG_PATH (and PKG_CONFIG_SYSROOT_DIR for a staged tree) set to find it.
# Strict flags: the installed headers must be clean C99 in a foreign build.

PKG        ?= sbms
OUT        ?= build
MODEL_C    ?= model.c
PKG_CONFIG ?= pkg-config
CC         ?= cc
SRC_DIR    := $(dir $(lastword $(MAKEFILE_LIST)))

PKG_CFLAGS := $(shell $(PKG_CONFIG) --cflags $(PKG))
PKG_LIBS   := $(shell $(PKG_CONFIG) --static --libs $(PKG))
ifeq ($(PKG_LIBS),)
$(error pkg-config finds no $(PKG))
endif

CONSUMER_CFLAGS := -std=c99 -pedantic -Wall -Wextra -Werror -O2 $(PKG_CFLAGS)

$(OUT)/consumer: $(OUT)/consumer.o $(OUT)/model.o
	$(CC) $(LDFLAGS) -o $@ $^ $(PKG_LIBS)

$(OUT)/consumer.o: $(SRC_DIR)consumer.c
	@mkdir -p $(@D)
	$(CC) $(CONSUMER_CFLAGS) $(CFLAGS) -c -o $@ $<

$(OUT)/model.o: $(MODEL_C)
	@mkdir -p $(@D)
	$(CC) $(CONSUMER_CFLAGS) $(CFLAGS) -c -o $@ $<
