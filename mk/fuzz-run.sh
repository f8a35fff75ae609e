#!/usr/bin/env bash
# mk/fuzz-run.sh MODE TARGET SECONDS FUZZ_DIR: one libFuzzer target (mk/fuzz.mk).
#   run    fuzz for SECONDS s over the committed seeds and the working corpus
#          FUZZ_DIR/corpus/TARGET (where new inputs go)
#   check  replay every committed regression input, then fuzz for SECONDS s over the
#          seeds (new inputs go to a scratch corpus, FUZZ_DIR/check-corpus/TARGET)
# The log goes to FUZZ_DIR/logs/TARGET.log, the outcome (passed, failed) to
# FUZZ_DIR/status/TARGET (read by mk/run-tests.sh); the last line printed is the outcome with the
# executions and coverage of libFuzzer's final statistics. Exit status: libFuzzer's
# (non-zero for a finding: a crash, a sanitizer report, a violated invariant, a timeout).
set -u
mode=$1 target=$2 seconds=$3 dir=$4
bin=$dir/bin/fuzz_$target
# a precision variant (NAME_float) shares the seeds and dictionary of NAME
base=${target%_float}
corpus=$dir/corpus/$target
# check: a fresh scratch corpus each time, so that its duration does not grow with what
# long runs have found (libFuzzer replays its whole corpus before the time limit counts)
if [ "$mode" = check ]; then
    corpus=$dir/check-corpus/$target
    rm -rf "$corpus"
fi
seeds=tests/fuzz/corpus/$base
regress=tests/fuzz/regressions/$target
dict=tests/fuzz/$base.dict
log=$dir/logs/$target.log
status=$dir/status/$target
mkdir -p "$corpus" "$dir/artifacts/$target" "$dir/logs" "$dir/status"
echo failed >"$status"

# per-target input size limits: the op sequences of the node targets, whole model files
case $base in
    model_json) max_len=8192 ;;
    eval_line)  max_len=2048 ;;
    *)          max_len=4096 ;;
esac
opts=(-max_len=$max_len -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
      -artifact_prefix="$dir/artifacts/$target/")
[ -f "$dict" ] && opts+=(-dict="$dict")

: >"$log"
if [ "$mode" = check ] && [ -d "$regress" ] && [ -n "$(ls -A "$regress")" ]; then
    n=$(ls -A "$regress" | wc -l)
    if ! "$bin" "${opts[@]}" "$regress"/* >>"$log" 2>&1; then
        tail -n 30 "$log"
        echo "fuzz $target: FAILED replaying $regress ($n inputs); log $log"
        exit 1
    fi
    echo "fuzz $target: $n regression inputs replayed" >>"$log"
fi
dirs=("$corpus")
[ -d "$seeds" ] && dirs+=("$seeds")
"$bin" "${opts[@]}" -max_total_time="$seconds" "${dirs[@]}" >>"$log" 2>&1
rc=$?
execs=$(grep -oE 'stat::number_of_executed_units: [0-9]+' "$log" | tail -n 1 | awk '{print $2}')
cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -n 1 | awk '{print $2}')
if [ $rc -ne 0 ]; then
    grep -B2 -A25 -E 'ERROR: libFuzzer|ERROR: AddressSanitizer|runtime error|invariant violated' \
        "$log" | head -n 60
    echo "fuzz $target: FAILED (status $rc) after ${execs:-?} executions; input in" \
         "$dir/artifacts/$target/; log $log"
    exit $rc
fi
echo passed >"$status"
echo "fuzz $target: ok, ${seconds} s, ${execs:-?} executions, cov ${cov:-?} edges" \
     "(corpus $(ls -A "$corpus" | wc -l) new + $( [ -d "$seeds" ] && ls -A "$seeds" | wc -l || echo 0) seeds)"
