#!/usr/bin/env bash
# mk/test-fresh.sh: the README's commands in a pristine Debian 12 root (`make test-fresh`).
#
#   bash mk/test-fresh.sh
#
# 1. root   A minimal bookworm root made by mmdebstrap (--variant=minbase, plus git, make
#           and ca-certificates), from this machine's apt sources and apt.conf settings,
#           cached as a tarball in $FRESH_CACHE (default ${XDG_CACHE_HOME:-$HOME/.cache}/sbms)
#           whose name carries a hash of that configuration; made again when it is older
#           than FRESH_MAX_AGE_DAYS (7) or when the configuration changes. The tarball is
#           mmdebstrap's output only: nothing the project installs ever goes into it.
#           It is unpacked into a temporary directory, which then receives this machine's
#           registry configuration only (apt sources, apt.conf and apt.conf.d, public apt
#           keyrings, /etc/pip.conf, the local CA certificates of
#           /usr/local/share/ca-certificates, resolv.conf and hosts) and a `git clone` of
#           the committed HEAD of this repository (uncommitted changes are not tested).
# 2. test   `make test` inside it, as root, in a private mount and pid namespace
#           (unshare) with /proc, a read-only /sys and /dev; the suite's SIL tests make
#           their own network namespaces inside.
# 3. sil    `make sil` there too.
#
# Prints the time of each step and fails on the first failure. Needs root and permission
# to make mount and pid namespaces; without them it fails and says so. The namespace's
# mounts vanish with it; the temporary root is removed on every exit (FRESH_KEEP=1 keeps
# it for a look, with the mounts gone).
#
# Knobs (environment): FRESH_CACHE, FRESH_MAX_AGE_DAYS, FRESH_KEEP, FRESH_SUITE (bookworm),
# FRESH_MAKEFLAGS (passed to both makes inside as MAKEFLAGS, e.g. -j2; empty by default).
set -euo pipefail

say() { printf 'test-fresh: %s\n' "$*" >&2; }
die() { say "FAIL: $*"; exit 1; }

suite=${FRESH_SUITE:-bookworm}
cache=${FRESH_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sbms}
max_age_days=${FRESH_MAX_AGE_DAYS:-7}
keep=${FRESH_KEEP:-0}
fresh_makeflags=${FRESH_MAKEFLAGS:-}

# --- preconditions: every one fails loudly, none is skipped --------------------------------
[ "$(id -u)" -eq 0 ] || die "needs root (mmdebstrap, chroot and mounts); run it as root"
repo=$(git -C "$(dirname "${BASH_SOURCE[0]}")/.." rev-parse --show-toplevel) \
    || die "not inside a git checkout"
for tool in mmdebstrap unshare mount chroot tar git sha256sum; do
    command -v "$tool" >/dev/null || die "\`$tool\` not found (make test-fresh installs mmdebstrap and mount first)"
done
if ! err=$(unshare --mount --pid --fork --kill-child -- sh -c \
        'mount --make-rprivate / && mount -t tmpfs none /mnt && umount /mnt' 2>&1); then
    die "mount and pid namespaces are not permitted here (unshare --mount --pid: ${err:-failed})"
fi

# --- this machine's registry configuration --------------------------------------------------
# what apt reads: sources.list, sources.list.d/*.list|*.sources, apt.conf, apt.conf.d/* (apt
# skips names with other characters and backup suffixes, and so does this)
sources=()
if [ -f /etc/apt/sources.list ] && grep -qE '^[[:space:]]*deb' /etc/apt/sources.list; then
    sources+=(/etc/apt/sources.list)
fi
for f in /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] && sources+=("$f")
done
[ ${#sources[@]} -gt 0 ] || die "no apt sources in /etc/apt/sources.list{,.d}"
aptconf=()
[ -f /etc/apt/apt.conf ] && aptconf+=(/etc/apt/apt.conf)
for f in /etc/apt/apt.conf.d/*; do
    b=${f##*/}
    [ -f "$f" ] || continue
    [[ $b =~ ^[A-Za-z0-9_.-]+$ ]] || continue
    case $b in *.dpkg-*|*.ucf-*|*.disabled*|*.bak|*.save|*.orig|*~) continue ;; esac
    aptconf+=("$f")
done

mm_args=(--variant=minbase --include=git,make,ca-certificates)
for f in "${aptconf[@]}"; do mm_args+=("--aptopt=$f"); done

# the cache key: the mmdebstrap command and the content of every file it reads
key=$( { printf '%s\n' "$suite" "${mm_args[@]}" "${sources[@]}"; cat "${sources[@]}" "${aptconf[@]}"; } \
       | sha256sum | cut -c1-16)
base_tar=$cache/$suite-minbase-$key.tar

# --- cleanup, on every exit path ------------------------------------------------------------
root=
cleanup() {
    local rc=$?
    if [ -n "$root" ] && [ -d "$root" ]; then
        # the mounts live in the namespace, which is gone with its last process; a mount
        # still visible here would mean otherwise, and then nothing is deleted
        if grep -qF " $root/" /proc/self/mountinfo; then
            say "mounts remain under $root; not removing it"
        elif [ "$keep" = 1 ]; then
            say "kept $root (FRESH_KEEP=1)"
        else
            rm -rf --one-file-system "$root"
        fi
    fi
    rm -f "$base_tar.tmp"
    exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
times=()

# --- step 1: the pristine root -------------------------------------------------------------
t0=$(now)
mkdir -p "$cache"
# older tarballs of another configuration are stale for good
find "$cache" -maxdepth 1 -name "$suite-minbase-*.tar" ! -name "${base_tar##*/}" -delete
if [ -f "$base_tar" ] && [ -z "$(find "$base_tar" -mtime +"$((max_age_days - 1))")" ]; then
    say "root: cached $base_tar"
else
    say "root: mmdebstrap $suite (sources: ${sources[*]}) -> $base_tar"
    rm -f "$base_tar.tmp"
    mmdebstrap --quiet "${mm_args[@]}" --format=tar "$suite" "$base_tar.tmp" "${sources[@]}" \
        || die "mmdebstrap failed"
    mv "$base_tar.tmp" "$base_tar"
fi

root=$(mktemp -d "${TMPDIR:-/tmp}/sbms-fresh.XXXXXX")
chmod 0755 "$root"
tar --numeric-owner -xpf "$base_tar" -C "$root"

# registry configuration: this machine's apt sources replace mmdebstrap's copy of them,
# its apt.conf.d files replace the 99mmdebstrap that repeats them
rm -f "$root/etc/apt/sources.list" "$root"/etc/apt/sources.list.d/* "$root/etc/apt/apt.conf.d/99mmdebstrap"
for f in "${sources[@]}" "${aptconf[@]}"; do cp -p "$f" "$root$f"; done
for d in /etc/apt/keyrings /etc/apt/trusted.gpg.d; do
    [ -d "$d" ] && cp -a "$d/." "$root$d/"
done
[ -f /etc/pip.conf ] && cp -p /etc/pip.conf "$root/etc/pip.conf"
if [ -d /usr/local/share/ca-certificates ]; then
    mkdir -p "$root/usr/local/share/ca-certificates"
    cp -a /usr/local/share/ca-certificates/. "$root/usr/local/share/ca-certificates/"
fi
cp -L /etc/resolv.conf "$root/etc/resolv.conf"
cp -L /etc/hosts "$root/etc/hosts"

# the committed HEAD, nothing else
head=$(git -C "$repo" rev-parse HEAD)
if [ -n "$(git -C "$repo" status --porcelain --untracked-files=no)" ]; then
    say "note: $repo has uncommitted changes; testing the committed HEAD ${head:0:12} only"
fi
git clone --quiet --no-local --no-checkout "$repo" "$root/root/sbms"
git -C "$root/root/sbms" checkout --quiet --detach "$head"
times+=("root $(elapsed "$t0") s")
say "root: $root ready, HEAD ${head:0:12} ($(elapsed "$t0") s)"

# --- inside: a private mount and pid namespace, chroot ---------------------------------
# in_root 'shell command': runs it in /root/sbms of the root as root, with a clean
# environment (proxy variables pass, if set: they are how this machine reaches its mirror)
in_root() {
    local envs=(PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
                HOME=/root LANG=C.UTF-8 TERM=dumb "MAKEFLAGS=$fresh_makeflags")
    local v
    for v in http_proxy https_proxy no_proxy HTTP_PROXY HTTPS_PROXY NO_PROXY; do
        [ -n "${!v:-}" ] && envs+=("$v=${!v}")
    done
    unshare --mount --pid --fork --kill-child -- env FRESH_ROOT="$root" bash -euc '
        r=$FRESH_ROOT
        mount --make-rprivate /
        mount -t proc proc "$r/proc"
        mount -t sysfs -o ro,nosuid,nodev,noexec sysfs "$r/sys"
        mount --rbind /dev "$r/dev"
        mount --make-rslave "$r/dev"
        exec chroot "$r" /usr/bin/env -i "$@"
    ' in_root "${envs[@]}" /bin/bash -ec "cd /root/sbms && $1"
}

in_root 'update-ca-certificates >/dev/null' || die "update-ca-certificates failed in the root"

# --- step 2: make test ------------------------------------------------------------------
t0=$(now)
say "test: make test (the README's first command, in the fresh root)"
in_root 'make test' || die "make test failed in the fresh root (after $(elapsed "$t0") s)"
times+=("deps+test $(elapsed "$t0") s")

# --- step 3: make sil -------------------------------------------------------------------
t0=$(now)
say "sil: make sil"
in_root 'make sil' || die "make sil failed in the fresh root (after $(elapsed "$t0") s)"
times+=("sil $(elapsed "$t0") s")

say "passed: $(IFS=,; printf '%s' "${times[*]}" | sed 's/,/, /g')"
