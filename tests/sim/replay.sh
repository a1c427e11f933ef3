#!/usr/bin/env bash
# aware sim --record and aware replay through the command line: a --clock sim recording (with a
# forced divergence, so faults are recorded too) replays bit for bit; a policy flight replays from
# the attached policy; a truncated recording replays up to its last complete chunk, as a prefix of
# the flight; another method on the same inputs is not expected to match; bad files exit 2.
# usage: replay.sh AWARE_BINARY WORK_DIR
set -euo pipefail
aware=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
fail() { echo "FAIL: $*" >&2; exit 1; }
key() { grep -o "\"$2\": [^,}]*" "$1/metrics.json" | head -1 | sed 's/.*: //'; }

"$aware" sim --scene building --method static:500 --seed 2 --duration 4 --clock sim --fault lio-kick \
  --out "$work/sim" --record "$work/kick.mcap" 2>/dev/null
"$aware" replay "$work/kick.mcap" --out "$work/rep" 2>"$work/rep.err" || fail "replay exited $?: $(cat "$work/rep.err")"
for f in est.tum gt.tum trace.csv landscape.csv; do
  cmp -s "$work/sim/$f" "$work/rep/$f" || fail "$f of the replay differs from the flight's"
done
[ "$(key "$work/rep" replay_outputs_differ)" = 0 ] || fail "outputs differ: $(cat "$work/rep/metrics.json")"
[ "$(key "$work/rep" replay_outputs_unmatched)" = 0 ] || fail "outputs unmatched"
[ "$(key "$work/rep" replay_outputs_compared)" -gt 1000 ] || fail "too few outputs compared"
[ "$(key "$work/rep" faults)" = 1 ] || fail "the kick was not replayed"
[ "$(key "$work/rep" lio_resets)" = "$(key "$work/sim" lio_resets)" ] || fail "resets differ"
[ "$(key "$work/rep" recording_complete)" = true ] || fail "a closed recording reads as incomplete"
echo "bit for bit: $(key "$work/rep" replay_outputs_compared) outputs, $(key "$work/rep" lio_resets) reset(s)"
"$aware" plot flight "$work/rep" >/dev/null 2>&1 && [ -s "$work/rep/trajectory.png" ] || fail "aware plot flight cannot draw the replay"

# The observability score's options travel with the recording.
"$aware" sim --scene adit --method static:500 --seed 2 --duration 6 --clock sim --realism nominal --out "$work/sim_obs" \
  --obs rotation_prior_rad=0.002,unknown_prior_isotropic=0.5,look_at_unseen_push=1 --record "$work/obs.mcap" 2>/dev/null
"$aware" replay "$work/obs.mcap" --out "$work/rep_obs" 2>/dev/null || fail "the --obs flight's replay exited $?"
cmp -s "$work/sim_obs/est.tum" "$work/rep_obs/est.tum" || fail "the --obs flight's replay differs"
"$aware" sim --scene adit --method static:500 --seed 2 --duration 6 --clock sim --realism nominal --out "$work/sim_plain" 2>/dev/null
cmp -s "$work/sim_obs/est.tum" "$work/sim_plain/est.tum" && fail "the --obs options changed nothing"

"$aware" sim --scene building --method aware --seed 3 --duration 3 --clock sim --out "$work/sim_aware" \
  --record "$work/aware.mcap" 2>/dev/null
"$aware" replay "$work/aware.mcap" --out "$work/rep_aware" 2>/dev/null || fail "policy replay exited $?"
cmp -s "$work/sim_aware/est.tum" "$work/rep_aware/est.tum" || fail "the policy flight's replay differs"
[ -s "$work/rep_aware/aware.int8" ] || fail "the attached policy was not written out"
echo "policy flight: replayed from the attached $(wc -c < "$work/rep_aware/aware.int8")-byte policy"

size=$(stat -c %s "$work/kick.mcap")
head -c $((size * 6 / 10)) "$work/kick.mcap" > "$work/cut.mcap"
"$aware" replay "$work/cut.mcap" --out "$work/rep_cut" 2>"$work/cut.err" || fail "truncated replay exited $?"
grep -q "replayed what it holds" "$work/cut.err" || fail "the truncation is not reported"
[ "$(key "$work/rep_cut" recording_truncated)" = true ] || fail "not reported truncated"
[ "$(key "$work/rep_cut" replay_outputs_differ)" = 0 ] || fail "a truncated replay's outputs differ"
full=$(wc -l < "$work/rep/est.tum")
cut=$(wc -l < "$work/rep_cut/est.tum")
[ "$cut" -gt 1 ] && [ "$cut" -lt "$full" ] || fail "truncated replay has $cut of $full poses"
head -n "$cut" "$work/rep/est.tum" | cmp -s - "$work/rep_cut/est.tum" || fail "the truncated replay is not a prefix"
echo "truncated at 60 %: $cut of $full poses, a prefix of the flight"

"$aware" replay "$work/kick.mcap" --method static:100 --out "$work/rep_other" 2>/dev/null || fail "replay with another method exited $?"
[ "$(key "$work/rep_other" replay_expected_identical)" = false ] || fail "another method claims to match"

printf '# .PCD v0.7\n' > "$work/not.mcap"
set +e
"$aware" replay "$work/not.mcap" --out "$work/rep_not" 2>"$work/not.err"
rc=$?
set -e
[ $rc -eq 2 ] || fail "a non-MCAP file exited $rc"
[ "$(wc -l < "$work/not.err")" -eq 1 ] || fail "not one line: $(cat "$work/not.err")"
echo "ok"
