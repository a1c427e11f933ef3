#!/bin/sh
# aware train end to end: a warm-start (cloning) update and a PPO update on short flights, the
# second by a resume that goes on counting, then the checkpoint through aware quantize into a
# policy that aware sim flies; the training plot.
set -eu
aware="$1"
dir="$2"
rollout="${3:-64}"  # 32 under the sanitizers: the same checks on half the flying
r=$((rollout / 4))  # decisions per update; each holds 5 frames (steps are frames)
ep=3; [ "$rollout" -lt 64 ] && ep=2  # episodes short enough that some end within the two updates
rm -rf "$dir"
mkdir -p "$dir"
common="--rollout $r --batch $((r / 2)) --epochs 2 --envs 2 --episode-s $ep --scenes spine,tunnel --checkpoint-every 1 --bc-steps 1 --eval-every 1 --eval-episode-s 2 --quiet"
"$aware" train --out "$dir/run" --steps 1 $common
for f in policy.f32 policy.f32.json train_log.csv episodes.csv calib.states trainer.state warm_start.f32; do
  test -s "$dir/run/$f" || { echo "missing $f"; exit 1; }
done
# One update; its steps are the frames flown: about 5 per decision.
s1=$(tail -n 1 "$dir/run/train_log.csv" | cut -d, -f2)
test "$(tail -n 1 "$dir/run/train_log.csv" | cut -d, -f1)" = 1
test "$s1" -ge $((r * 4)) && test "$s1" -le $((r * 6))
"$aware" train --out "$dir/run" --steps $((s1 + 1)) --resume $common
s2=$(tail -n 1 "$dir/run/train_log.csv" | cut -d, -f2)
test "$(tail -n 1 "$dir/run/train_log.csv" | cut -d, -f1)" = 2
test "$s2" -gt "$s1"
grep -q "\"steps\": $s2" "$dir/run/policy.f32.json"
# Each update was evaluated on held-out seeds: one row per update, one episode per scene.
test "$(wc -l < "$dir/run/eval_log.csv")" = 3
test "$(wc -l < "$dir/run/eval_episodes.csv")" = 5
awk -F, 'NR > 1 && ($4 !~ /^-?[0-9.e+-]+$/ || $5 !~ /^[0-9.e+-]+$/) { print "bad eval row: " $0; exit 1 }' "$dir/run/eval_log.csv"
# Evaluation seeds that overlap the training seeds are refused.
if "$aware" train --out "$dir/bad" --steps 1 --eval-seed-base 1500 --quiet 2> "$dir/bad.txt"; then exit 1; fi
grep -q "overlap the training seeds" "$dir/bad.txt"
# The first update cloned the oracle (column clone), the second was PPO.
awk -F, 'NR == 1 && $NF != "clone" { exit 1 } NR == 2 && $NF != 1 { exit 1 } NR == 3 && $NF != 0 { exit 1 }' "$dir/run/train_log.csv"
# The learning rate follows the steps done over the paper's 3e6 (not --steps, which the resume
# changed): a few hundred steps in, the PPO update ran within 0.1 % of the start value (1e-4); the
# cloning one at --bc-lr (3e-4).
awk -F, 'NR == 2 && $6 != 0.0003 { print "cloning learning rate " $6; exit 1 }
         NR > 2 && ($6 < 0.999e-4 || $6 > 1e-4) { print "update " $1 ": learning rate " $6; exit 1 }' "$dir/run/train_log.csv"
# Finite rewards and losses in every row.
awk -F, 'NR > 1 { for (i = 9; i <= NF; i++) if ($i !~ /^-?[0-9.e+-]+$/) { print "bad field " i ": " $i; exit 1 } }' "$dir/run/train_log.csv"
# Episodes start along their paths (the first half), not all at the start.
head -n 1 "$dir/run/episodes.csv" | grep -q ',start_along_m$'
awk -F, 'NR > 1 && $14 > 0 { n++ } END { exit n == 0 }' "$dir/run/episodes.csv"
"$aware" plot training "$dir/run" > /dev/null
test -s "$dir/run/training.png"
"$aware" quantize --in "$dir/run/policy.f32" --calib "$dir/run/calib.states" --synthetic 20 --out "$dir/aware.int8" > "$dir/quantize.txt"
"$aware" sim --scene spine --method aware --policy "$dir/aware.int8" --seed 1 --duration 4 --clock sim --out "$dir/fly"
grep -q '"policy_inferences": [1-9]' "$dir/fly/metrics.json"
grep -q '"diverged": false' "$dir/fly/metrics.json"
echo "train smoke: ok"
