#!/usr/bin/env bash
# Usage: clients_offline.sh SOURCE_DIR
#
# What the client scripts do without a daemon: every script has --help (exit 0, with its
# usage and the exit codes), rejects a bad command line with exit 2 and one line on stderr,
# and reports an unreachable daemon with exit 4 and one line on stderr naming the address.
set -euo pipefail
src=$(realpath "${1:?usage: clients_offline.sh SOURCE_DIR}")
C="$src/clients"
scripts=(submit status watch runs observables plot cancel sweep)
fail() { printf 'FAIL: %s\n' "$*" >&2; exit 1; }
tmp=$(mktemp -d "${TMPDIR:-/tmp}/granulard-clients.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

# A loopback port nothing listens on.
port=""
for _ in $(seq 50); do
  p=$((20000 + RANDOM % 40000))
  if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then port=$p; break; fi
done
[ -n "$port" ] || fail "no free loopback port"
export GRANULARD_URL="http://127.0.0.1:$port" GRANULARD_TIMEOUT=5

# expect CODE CMD...: runs CMD, checks its exit code and that stderr is one line (or empty for 0).
expect() {
  local want=$1 rc=0; shift
  timeout 30 "$@" >"$tmp/out" 2>"$tmp/err" || rc=$?
  [ "$rc" = "$want" ] || fail "$* exited $rc, expected $want; stderr: $(cat "$tmp/err")"
  if [ "$want" != 0 ]; then
    [ "$(wc -l <"$tmp/err")" = 1 ] || fail "$*: expected one line on stderr, got: $(cat "$tmp/err")"
    grep -q "^${1##*/}: " "$tmp/err" || fail "$*: the message does not start with the script's name"
  fi
}

for s in "${scripts[@]}"; do
  [ -x "$C/$s" ] || fail "clients/$s is missing or not executable"
  expect 0 "$C/$s" --help
  grep -q '^Usage: ' "$tmp/out" || fail "$s --help has no Usage line"
  grep -q '^Exit codes: 0 success' "$tmp/out" || fail "$s --help does not list the exit codes"
  expect 2 "$C/$s" --no-such-option
done
grep -q -- '--omega W' < <("$C/submit" --help) || fail "submit --help does not list the request flags"
grep -q -- '--omega W' < <("$C/sweep" --help) || fail "sweep --help does not list the request flags"

# Bad command lines (2), caught before any request.
expect 2 "$C/submit"
expect 2 "$C/submit" /nonexistent/run.json
expect 2 "$C/watch"
expect 2 "$C/watch" some-id --idle abc
expect 2 "$C/observables" some-id theta --from abc
expect 2 "$C/plot" some-id
expect 2 "$C/plot" some-id theta --xyz
expect 2 "$C/cancel"
expect 2 "$C/sweep" --scenario drum --values 1,2 --summary theta_mean_deg
echo 'not json' >"$tmp/bad.json"
expect 2 "$C/submit" "$tmp/bad.json" --seed 3

# No daemon (4): every script that talks to it.
expect 4 "$C/status"
grep -q "cannot reach granulard at $GRANULARD_URL" "$tmp/err" || fail "status does not name the address: $(cat "$tmp/err")"
expect 4 "$C/status" some-id
expect 4 "$C/submit" --scenario drum --preset quick
expect 4 "$C/submit" --scenario drum --dry-run
expect 4 "$C/watch" some-id --retry-for 1
expect 4 "$C/runs"
expect 4 "$C/observables" some-id
expect 4 "$C/observables" some-id theta
expect 4 "$C/plot" some-id theta -o "$tmp/x.svg"
expect 4 "$C/plot" some-id --snapshot -o "$tmp/x.svg"
expect 4 "$C/cancel" some-id
expect 4 "$C/sweep" --scenario drum --param drum.omega --values 1,2 --summary theta_mean_deg
[ ! -e "$tmp/x.svg" ] || fail "plot left a file behind without an answer"
# status --wait keeps trying, then gives up.
start=$SECONDS
expect 4 "$C/status" --wait 2
[ $((SECONDS - start)) -ge 2 ] || fail "status --wait 2 gave up early"
echo "clients offline: PASS (${#scripts[@]} scripts)"
