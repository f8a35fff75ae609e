#!/usr/bin/python3
"""Link-level proof that the sbms core allocates nothing and needs nothing but libm.

  check_symbols.py [--nm NM] --allow FILE OBJECT...     objects of the core
  check_symbols.py [--nm NM] --deny-only ELF...         a final program (no allow list)

Runs NM -P (POSIX output: name, type, value, size) on the files and fails if

  * any symbol, defined or undefined, is an allocation function (malloc and friends,
    listed in DENY below): the core must not call, define or wrap one;
  * (without --deny-only) any symbol the objects leave undefined is neither defined by
    another of the objects nor named in the --allow file (one name per line, '#' starts
    a comment): so the core links against exactly that list and nothing else.

Prints the undefined symbols that remain, i.e. what the core needs from outside.
Exit status: 0 iff the proof holds; 1 if it does not; 2 on bad input.
"""
import argparse
import subprocess
import sys

# Allocation entry points of C, POSIX, glibc, newlib (the _r reentrant forms), the C++
# runtime (operator new/delete), and the system calls beneath them.
DENY = {
    'malloc', 'calloc', 'realloc', 'free', 'aligned_alloc', 'posix_memalign', 'memalign',
    'valloc', 'pvalloc', 'reallocarray', 'malloc_usable_size', 'strdup', 'strndup',
    'alloca', '__builtin_alloca', '__libc_malloc', '__libc_calloc', '__libc_realloc',
    '__libc_free', '_malloc_r', '_calloc_r', '_realloc_r', '_free_r', '_memalign_r',
    '_malloc_usable_size_r', 'sbrk', '_sbrk', '_sbrk_r', 'brk', 'mmap', 'mmap64',
    '_Znwm', '_Znam', '_Znwj', '_Znaj', '_ZdlPv', '_ZdaPv', '_ZdlPvm', '_ZdaPvm',
}


def read_allow(path):
    names = set()
    with open(path, encoding='utf-8') as f:
        for line in f:
            line = line.split('#', 1)[0].strip()
            if line:
                names.add(line)
    return names


def symbols(nm, path):
    """Returns (defined, undefined) name sets of one object or program."""
    out = subprocess.run([nm, '-P', path], check=True, capture_output=True, text=True).stdout
    defined, undefined = set(), set()
    for line in out.splitlines():
        parts = line.split()
        # archive members print "lib.a[member.o]:" headers; objects print nothing extra
        if len(parts) < 2 or parts[0].endswith(':'):
            continue
        name, kind = parts[0], parts[1]
        if kind in ('U', 'w', 'v'):
            undefined.add(name)
        else:
            defined.add(name)
    return defined, undefined


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('files', nargs='+')
    ap.add_argument('--nm', default='nm')
    ap.add_argument('--allow', help='file listing the undefined symbols the core may use')
    ap.add_argument('--deny-only', action='store_true',
                    help='only check for allocation functions (for a final program)')
    ap.add_argument('--label', default='', help='name of what is checked, for the output')
    args = ap.parse_args()
    if not args.deny_only and not args.allow:
        ap.error('--allow FILE is required unless --deny-only')

    failures = []
    defined, undefined = set(), set()
    try:
        for path in args.files:
            d, u = symbols(args.nm, path)
            for name in sorted((d | u) & DENY):
                failures.append(f'{path}: allocation symbol {name}')
            defined |= d
            undefined |= u
    except (OSError, subprocess.CalledProcessError) as e:
        print(f'check_symbols: {e}', file=sys.stderr)
        return 2

    label = args.label or f'{len(args.files)} files'
    if args.deny_only:
        if not failures:
            print(f'{label}: no allocation symbol ({", ".join(sorted(DENY)[:6])}, ... '
                  f'{len(DENY)} names) in {len(defined | undefined)} symbols')
    else:
        allow = read_allow(args.allow)
        external = undefined - defined
        for name in sorted(external - allow):
            failures.append(f'undefined symbol {name} is not in {args.allow}')
        if not failures:
            print(f'{label}: no allocation symbol; external references: '
                  f'{" ".join(sorted(external)) or "(none)"} (all in {args.allow})')
    for f in failures:
        print(f'check_symbols: FAIL: {f}', file=sys.stderr)
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
