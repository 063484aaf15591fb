#!/bin/sh
# `granulard bench peers` pins itself to one CPU: bad --cpu values are refused with a
# message naming the option (exit 2); a CPU outside the allowed set is reported in the
# output and the command runs on unpinned; the default pins to the first allowed CPU and
# says so in the JSON. LAMMPS is not needed: a missing lmp runs granulard alone.
set -eu
bin=$1
fail() { echo "peers cli check failed: $*"; exit 1; }
for bad in abc -1 1.5 99999 ""; do
  set +e
  err=$("$bin" bench peers --cpu "$bad" 2>&1 >/dev/null)
  rc=$?
  set -e
  [ "$rc" -eq 2 ] || fail "--cpu '$bad' exit $rc, not 2"
  printf "%s" "$err" | grep -q -- "--cpu" || fail "--cpu '$bad': the message does not name --cpu: $err"
done
set +e
err=$("$bin" bench peers --cpu 0 --no-pin 2>&1 >/dev/null)
rc=$?
set -e
[ "$rc" -eq 2 ] || fail "--cpu with --no-pin exit $rc, not 2"
printf "%s" "$err" | grep -q -- "--no-pin" || fail "--cpu with --no-pin: $err"

first=$(sed -n "s/^Cpus_allowed_list:[[:space:]]*//p" /proc/$$/status | sed "s/[-,].*//")
common="--lmp granulard-no-such-lmp --seeds 3 --scene drum300_haff_werner --json"
# 1023: the largest CPU_SETSIZE number, outside any allowed set of this machine.
out=$("$bin" bench peers --cpu 1023 $common 2>/dev/null) || fail "an unusable CPU stopped the command"
printf "%s\n" "$out" | jq -e '.affinity.pinned == false and .affinity.asked == 1023 and .affinity.cpu == null
  and (.affinity.error | test("not in")) and (.scenes[0].seeds | length) == 3' >/dev/null ||
  fail "unpinned run: $(printf "%s" "$out" | jq -c .affinity)"
out=$("$bin" bench peers $common 2>/dev/null) || fail "the default run failed"
printf "%s\n" "$out" | jq -e --argjson c "$first" '.affinity.pinned == true and .affinity.cpu == $c
  and .affinity.error == null and (.scenes[0].seeds[0].granulard.overlap_end > 0)' >/dev/null ||
  fail "default pinning: $(printf "%s" "$out" | jq -c .affinity)"
echo "bench peers pinning: ok"
