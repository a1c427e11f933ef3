#!/usr/bin/env bash
# aware bench accuracy is deterministic: the same small suite with --jobs 1 and --jobs 2 gives
# byte-identical per-flight metrics.json and tables, and three shards merged give the unsharded
# run's tables byte for byte; a suite directory refuses other options.
#   tests/sim/accuracy_suite.sh build/bin/aware WORKDIR [FLIGHT_SECONDS]
set -u
aware=$1
work=$2
seconds=${3:-5}
fail() { echo "FAIL: $*"; exit 1; }
rm -rf "$work"
suite=(--scenes building,tunnel --methods static:500,fixed-slow --seeds 2 --duration "$seconds")
"$aware" bench accuracy "${suite[@]}" --jobs 1 --out "$work/j1" > /dev/null 2>&1 || fail "--jobs 1"
"$aware" bench accuracy "${suite[@]}" --jobs 2 --out "$work/j2" > /dev/null 2>&1 || fail "--jobs 2"
n=0
for m in "$work"/j1/runs/*/*/seed*/metrics.json; do
  other=$work/j2/${m#"$work"/j1/}
  cmp -s "$m" "$other" || fail "${m#"$work"/j1/} differs between --jobs 1 and --jobs 2"
  n=$((n + 1))
done
[ "$n" -eq 8 ] || fail "expected 8 flights, found $n"
for i in 0 1 2; do
  "$aware" bench accuracy "${suite[@]}" --jobs 1 --shard "$i/3" --out "$work/shards" > /dev/null 2>&1 || fail "shard $i/3"
done
"$aware" bench accuracy --merge "$work/shards" > /dev/null 2>&1 || fail "merge"
for f in ape_table.md ape_table.csv ape_table.json flights.csv; do
  cmp -s "$work/j1/$f" "$work/j2/$f" || fail "$f differs between --jobs 1 and --jobs 2"
  cmp -s "$work/shards/$f" "$work/j1/$f" || fail "$f: three shards merged differ from the unsharded run"
done
# What each method did: the behaviour table, and static:500 flew its weight (flights.csv column 15).
grep -q '^What each method did' "$work/j1/ape_table.md" || fail "ape_table.md has no behaviour table"
grep -q '"behaviour": {"lambda_obs_mean": 500,' "$work/j1/ape_table.json" || fail "ape_table.json: no behaviour of static:500"
awk -F, 'NR > 1 && $2 == "static:500" && $15 != 500 { bad = 1 } END { exit bad }' "$work/j1/flights.csv" ||
  fail "flights.csv: static:500's lambda_obs_mean is not 500"
# Same directory, another suite: refused with one line and status 2.
"$aware" bench accuracy --scenes building --methods static:500 --seeds 1 --duration 5 --out "$work/j1" > /dev/null 2>&1
[ $? -eq 2 ] || fail "a different suite into the same directory was not refused"
# A method added to a suite: its flights are flown, the others kept byte for byte.
cp -r "$work/j1" "$work/add"
"$aware" bench accuracy --from "$work/add" --add-methods fixed-fast --jobs 2 > /dev/null 2>&1 || fail "--add-methods"
grep -q '^methods = static:500,fixed-slow,fixed-fast$' "$work/add/suite.txt" || fail "suite.txt was not extended"
[ "$(ls -d "$work"/add/runs/*/fixed-fast/seed* | wc -l)" -eq 4 ] || fail "the added method's 4 flights are missing"
for m in "$work"/j1/runs/*/*/seed*/metrics.json; do
  cmp -s "$m" "$work/add/${m#"$work"/j1/}" || fail "${m#"$work"/j1/} changed when a method was added"
done
"$aware" bench accuracy --from "$work/add" --add-methods wobble > /dev/null 2>&1
[ $? -eq 2 ] || fail "an unknown method was added"
# Missing flights: the merge says so and exits 1.
rm "$work/shards/runs/tunnel/static_500/seed1/status"
"$aware" bench accuracy --merge "$work/shards" > /dev/null 2>&1 && fail "merge with a missing flight exited 0"
echo "PASS: $n flights identical with --jobs 1 and 2; 3 shards + merge = unsharded"
