# mk/fresh.mk: `make test-fresh`, the README's commands (`make test`, then `make sil`) in a
# pristine Debian 12 root, as a new user on a new machine would run them (mk/test-fresh.sh
# says how). Needs root and mount/pid namespaces. The host tools it needs are installed
# first, by this target only (they are not part of `make deps`): mmdebstrap, which builds
# the root, and mount, util-linux (unshare, chroot) and git, which enter and fill it.
#
#   make test-fresh [FRESH_MAKEFLAGS=-j2] [FRESH_KEEP=1] [FRESH_MAX_AGE_DAYS=7]
#
# The base root is cached in ${XDG_CACHE_HOME:-$HOME/.cache}/sbms/ (FRESH_CACHE).

FRESH_DEB_PACKAGES := mmdebstrap mount util-linux git
FRESH_MAKEFLAGS    ?=
FRESH_KEEP         ?= 0
FRESH_MAX_AGE_DAYS ?= 7

.PHONY: test-fresh

test-fresh:
	$(Q)$(MAKE) --no-print-directory deps-debian DEB_PACKAGES='$(FRESH_DEB_PACKAGES)'
	$(Q)FRESH_MAKEFLAGS='$(FRESH_MAKEFLAGS)' FRESH_KEEP='$(FRESH_KEEP)' \
	    FRESH_MAX_AGE_DAYS='$(FRESH_MAX_AGE_DAYS)' bash mk/test-fresh.sh
