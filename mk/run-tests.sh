#!/usr/bin/env bash
# Runs the CMocka test programs, then pytest, and prints one summary at the end.
#
#   mk/run-tests.sh [--env 'VAR=value ...'] [--pytest PYTHON DIR] [--fuzz DIR 'TARGET...']
#                   -- PROGRAM...
#
# Every program runs, with the --env assignments in its environment (not pytest's), even
# when an earlier one failed; cmocka's own output stays visible.
# pytest runs as `cd DIR/.. && PYTHON -m pytest -q DIR-basename`; it is skipped, with a
# message, when DIR does not exist or holds no tests. --fuzz counts the fuzz targets that
# make fuzz-check ran before (mk/fuzz.mk): DIR/TARGET holds "passed" or "failed"; a
# missing file counts as failed (not built or not run). Exit status 0 iff everything passed.
set -uo pipefail

python= pydir= prog_env=()
if [ "${1-}" = --env ]; then read -r -a prog_env <<<"$2"; shift 2; fi
if [ "${1-}" = --pytest ]; then python=$2 pydir=$3; shift 3; fi
fuzz_dir= fuzz_targets=()
if [ "${1-}" = --fuzz ]; then fuzz_dir=$2; read -r -a fuzz_targets <<<"$3"; shift 3; fi
case $python in /*|'') ;; *) python=$PWD/$python ;; esac
[ "${1-}" = -- ] && shift

log=$(mktemp) || exit 2
trap 'rm -f "$log"' EXIT

c_pass=0 c_fail=0 bad_progs=()
for prog in "$@"; do
    name=${prog##*/}
    printf '\n==== %s\n' "$name"
    env ${prog_env[@]+"${prog_env[@]}"} "$prog" 2>&1 | tee "$log"
    rc=${PIPESTATUS[0]}
    # cmocka's summary lines: "[  PASSED  ] N test(s)." and "[  FAILED  ] N test(s), ..."
    p=$(sed -n 's/^\[  PASSED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -n 1)
    f=$(sed -n 's/^\[  FAILED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -n 1)
    c_pass=$((c_pass + ${p:-0}))
    c_fail=$((c_fail + ${f:-0}))
    if [ "$rc" -ne 0 ]; then
        bad_progs+=("$name (exit $rc)")
        # a crash or sanitizer abort reports no count of its own: count it once
        [ -z "$f" ] && c_fail=$((c_fail + 1))
    fi
done

py_status=skipped py_pass=0 py_fail=0
if [ -n "$pydir" ]; then
    printf '\n==== pytest %s\n' "$pydir"
    if [ ! -d "$pydir" ]; then
        echo "pytest: $pydir does not exist yet; skipped"
    else
        (cd "$(dirname "$pydir")" && "$python" -m pytest -q "$(basename "$pydir")") 2>&1 | tee "$log"
        rc=${PIPESTATUS[0]}
        last=$(grep -E '[0-9]+ (passed|failed|error)' "$log" | tail -n 1)
        py_pass=$(grep -oE '[0-9]+ passed' <<<"$last" | awk '{s += $1} END {print s + 0}')
        py_fail=$(grep -oE '[0-9]+ (failed|errors?)' <<<"$last" | awk '{s += $1} END {print s + 0}')
        case $rc in
            0) py_status=passed ;;
            5) py_status=skipped; echo "pytest: no tests collected in $pydir; skipped" ;;
            *) py_status=failed; [ "$py_fail" -eq 0 ] && py_fail=1 ;;
        esac
    fi
fi

fz_pass=0 fz_fail=0 bad_fuzz=()
for t in ${fuzz_targets[@]+"${fuzz_targets[@]}"}; do
    if [ "$(cat "$fuzz_dir/$t" 2>/dev/null)" = passed ]; then
        fz_pass=$((fz_pass + 1))
    else
        fz_fail=$((fz_fail + 1)) bad_fuzz+=("$t")
    fi
done

total_pass=$((c_pass + py_pass + fz_pass)) total_fail=$((c_fail + py_fail + fz_fail))
printf '\n==== summary\n'
printf 'cmocka: %d passed, %d failed (%d programs)\n' "$c_pass" "$c_fail" "$#"
if [ ${#fuzz_targets[@]} -gt 0 ]; then
    printf 'fuzz: %d passed, %d failed (replay and short run of each target)\n' "$fz_pass" "$fz_fail"
    for b in ${bad_fuzz[@]+"${bad_fuzz[@]}"}; do printf '  FAILED fuzz target: %s (log: build/fuzz/logs/%s.log)\n' "$b" "$b"; done
fi
for b in "${bad_progs[@]}"; do printf '  FAILED program: %s\n' "$b"; done
printf 'pytest: %s (%d passed, %d failed)\n' "$py_status" "$py_pass" "$py_fail"
if [ "$total_fail" -eq 0 ] && [ "${#bad_progs[@]}" -eq 0 ] && [ "$py_status" != failed ]; then
    printf 'make test: PASSED\n'
    printf 'total: %d passed, %d failed\n' "$total_pass" "$total_fail"
    exit 0
fi
printf 'make test: FAILED\n'
printf 'total: %d passed, %d failed\n' "$total_pass" "$total_fail"
exit 1
