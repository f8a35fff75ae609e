#!/usr/bin/env bash
# tests/bench/run.sh: the steps of `make bench` (mk/bench.mk passes the settings).
#
#   SBMS_BENCH    sbms-bench program
#   PIN_BENCH     pinocchio-bench program, or empty for the sbms figures only
#   BENCH_MODELS  model files;  BENCH_OUT  output directory
#   BENCH_ROUNDS  alternations of the two programs (with PIN_BENCH)
#   BENCH_COUNT   evaluations per figure under callgrind;  BENCH_ARGS  extra timing options
#
# 1. sbms-bench: timing -> $BENCH_OUT/core.json and a Markdown table
# 2. sbms-bench under callgrind -> $BENCH_OUT/callgrind/sbms.out.*
# 3. with PIN_BENCH: the Pinocchio-vs-sbms check (stops here on a mismatch), Pinocchio
#    under callgrind, then BENCH_ROUNDS rounds of sbms-bench and pinocchio-bench in turn
#    -> $BENCH_OUT/rounds/
# 4. sbms-bench --curve under callgrind: the core and the plant on random models n = 1..12
#    -> $BENCH_OUT/callgrind/curve.out.*
# 5. bench_report.py -> $BENCH_OUT/bench.json, the summary tables and cost_vs_n.png
set -euo pipefail

: "${SBMS_BENCH:?}" "${BENCH_MODELS:?}" "${BENCH_OUT:?}"
PIN_BENCH=${PIN_BENCH:-}
BENCH_ROUNDS=${BENCH_ROUNDS:-5}
BENCH_COUNT=${BENCH_COUNT:-2000}
BENCH_CURVE_COUNT=${BENCH_CURVE_COUNT:-200}
BENCH_PYTHON=${BENCH_PYTHON:-python3}
read -r -a models <<<"$BENCH_MODELS"
read -r -a args <<<"${BENCH_ARGS:-}"
here=$(dirname "$0")
cg="$BENCH_OUT/callgrind"
rounds="$BENCH_OUT/rounds"

mkdir -p "$BENCH_OUT" "$cg"
rm -f "$cg"/sbms.out* "$cg"/pinocchio.out* "$cg"/curve.out*

echo
"$SBMS_BENCH" "${args[@]}" --out "$BENCH_OUT/core.json" "${models[@]}"

echo
echo "callgrind: $BENCH_COUNT evaluations per figure (sbms)"
valgrind --tool=callgrind -q --callgrind-out-file="$cg/sbms.out" \
    "$SBMS_BENCH" --count "$BENCH_COUNT" "${models[@]}"

echo "callgrind: $BENCH_CURVE_COUNT evaluations per figure, random models n = 1..12 (sbms)"
valgrind --tool=callgrind -q --callgrind-out-file="$cg/curve.out" \
    "$SBMS_BENCH" --curve --count "$BENCH_CURVE_COUNT"

report=(--core "$BENCH_OUT/core.json" --callgrind "$cg" --count "$BENCH_COUNT"
        --curve-count "$BENCH_CURVE_COUNT" --png "$BENCH_OUT/cost_vs_n.png"
        --out "$BENCH_OUT/bench.json")

if [ -n "$PIN_BENCH" ]; then
    echo
    echo "check: Pinocchio's reduced H*, c* against sbms's at the benchmark states"
    "$PIN_BENCH" --check "${models[@]}"

    echo
    echo "callgrind: $BENCH_COUNT evaluations per figure (Pinocchio)"
    valgrind --tool=callgrind -q --callgrind-out-file="$cg/pinocchio.out" \
        "$PIN_BENCH" --quiet --count "$BENCH_COUNT" "${models[@]}"

    rm -rf "$rounds"
    mkdir -p "$rounds"
    echo
    for r in $(seq 1 "$BENCH_ROUNDS"); do
        echo "round $r/$BENCH_ROUNDS: sbms-bench, pinocchio-bench"
        "$SBMS_BENCH" "${args[@]}" --quiet --out "$rounds/sbms-$r.json" "${models[@]}"
        "$PIN_BENCH" "${args[@]}" --quiet --out "$rounds/pinocchio-$r.json" "${models[@]}"
    done
    report+=(--rounds "$rounds")
fi

echo
"$BENCH_PYTHON" "$here/bench_report.py" "${report[@]}"
