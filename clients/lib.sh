# shellcheck shell=bash
# clients/lib.sh: the code every client script shares. Sourced, never run.
#
# Environment:
#   GRANULARD_URL      the daemon's address (default http://127.0.0.1:8080)
#   GRANULARD_TOKEN    sent as "Authorization: Bearer <token>" when set
#   GRANULARD_TIMEOUT  seconds allowed for one ordinary request (default 30)
#
# Exit codes, the same for every script:
readonly GD_EXIT_OK=0           # success (a watched run succeeded)
readonly GD_EXIT_FAILED=1       # the run failed
readonly GD_EXIT_USAGE=2        # bad command line
readonly GD_EXIT_ANSWER=3       # the daemon answered with an error (4xx/5xx problem+json)
readonly GD_EXIT_UNREACHABLE=4  # no answer: connection refused, timeout, dropped connection
readonly GD_EXIT_CANCELLED=5    # the run was cancelled
readonly GD_EXIT_INTERRUPTED=6  # the run was interrupted (daemon stopped; resumes on its next start)
readonly GD_EXIT_TIMEOUT=7      # gave up waiting (--timeout) while the run was still going

readonly GD_EXITS_HELP='Environment: GRANULARD_URL (default http://127.0.0.1:8080), GRANULARD_TOKEN (sent as a
Bearer token), GRANULARD_TIMEOUT (seconds per request, default 30).
Exit codes: 0 success, 1 run failed, 2 bad command line, 3 the daemon answered an error,
4 daemon unreachable, 5 run cancelled, 6 run interrupted, 7 gave up waiting (--timeout).'

GRANULARD_URL=${GRANULARD_URL:-http://127.0.0.1:8080}
GRANULARD_URL=${GRANULARD_URL%/}
GD_TIMEOUT=${GRANULARD_TIMEOUT:-30}
gd_prog=${0##*/}

for gd_cmd in curl jq; do
  command -v "$gd_cmd" >/dev/null 2>&1 || {
    printf '%s: %s is required (Debian: apt-get install %s)\n' "$gd_prog" "$gd_cmd" "$gd_cmd" >&2
    exit "$GD_EXIT_USAGE"
  }
done

# Scratch space, private to this process, removed on exit. The token goes into a file here
# (mode 600) and reaches curl as "-H @file", so it never shows up in the process list.
gd_tmp=$(mktemp -d "${TMPDIR:-/tmp}/granulard-client.XXXXXX") || exit "$GD_EXIT_USAGE"
trap 'rm -rf "$gd_tmp"' EXIT
# A signal would end bash without its EXIT trap: each becomes an exit (128 + its number).
trap 'exit 129' HUP
trap 'exit 130' INT
trap 'exit 143' TERM

# gd_exec PROGRAM ARGS...: becomes another script. exec skips the EXIT trap, so the scratch
# space goes first (the other script makes its own).
gd_exec() {
  rm -rf "$gd_tmp"
  exec "$@"
}
gd_auth=()
if [ -n "${GRANULARD_TOKEN:-}" ]; then
  (umask 077; printf 'Authorization: Bearer %s\n' "$GRANULARD_TOKEN" >"$gd_tmp/auth")
  gd_auth=(-H "@$gd_tmp/auth")
fi

# ---- messages and command line ----

gd_die() {  # gd_die CODE MESSAGE...: one line on stderr, then exit CODE
  local code=$1; shift
  printf '%s: %s\n' "$gd_prog" "$*" >&2
  exit "$code"
}
gd_warn() { printf '%s: %s\n' "$gd_prog" "$*" >&2; }
gd_usage_error() { gd_die "$GD_EXIT_USAGE" "$* (see $gd_prog --help)"; }

# The script's leading comment block (after the shebang) is its --help; a line "@flags" in
# it stands for the request flags submit and sweep share, "@exits" for the exit codes.
gd_help() {
  local l
  sed -n '2,/^[^#]/{/^#/!q;s/^# \{0,1\}//;p}' "$0" | while IFS= read -r l; do
    case $l in
      @flags) printf '%s\n' "$GD_FLAGS_HELP" ;;
      @exits) printf '%s\n' "$GD_EXITS_HELP" ;;
      *) printf '%s\n' "$l" ;;
    esac
  done
  exit "$GD_EXIT_OK"
}

# gd_split_args ARGS...: sets GD_ARGS, with "--name=value" split into "--name" "value".
gd_split_args() {
  GD_ARGS=()
  local a rest=0
  for a in "$@"; do
    if [ "$rest" = 1 ]; then GD_ARGS+=("$a"); continue; fi
    case $a in
      --) rest=1; GD_ARGS+=("$a") ;;
      --*=*) GD_ARGS+=("${a%%=*}" "${a#*=}") ;;
      *) GD_ARGS+=("$a") ;;
    esac
  done
}

# gd_need_value OPTION COUNT: an option's value must be there ($# of the caller after the option).
gd_need_value() { [ "$2" -ge 2 ] || gd_usage_error "$1 needs a value"; }

gd_is_number() { [[ $1 =~ ^-?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?$ ]]; }

# ---- HTTP ----

# gd_problem_line BODY_FILE STATUS: the daemon's error as one line. For problem+json it
# quotes "detail" (or "title") and names the offending fields' JSON pointers.
gd_problem_line() {
  local body=$1 status=$2 line=""
  if [ -s "$body" ]; then
    line=$(jq -r '
      def oneline: tostring | gsub("[\r\n\t]+"; " ");
      if type == "object" then
        ((.detail // .title // "") | oneline) as $d
        | ([.errors[]? | .pointer? // empty] + [(.pointer? // empty)] | unique | join(", ")) as $p
        | (if $d == "" then "" else "\"" + $d + "\"" end)
          + (if $p == "" then "" else " (at " + $p + ")" end)
      else empty end' "$body" 2>/dev/null) || line=""
    if [ -z "$line" ]; then  # not JSON: the first line of the body, shortened
      line=$(head -c 200 "$body" | head -n 1 | tr -d '\r')
      [ -z "$line" ] || line="\"$line\""
    fi
  fi
  printf 'daemon answered %s%s' "$status" "${line:+: $line}"
}

# gd_http METHOD PATH OUTFILE [curl args...]: one request. Sets GD_STATUS (HTTP status) and
# GD_HEADERS (file with the response headers). Returns 0 when an answer came (any status),
# 1 when the daemon could not be reached (GD_CURL_ERROR says why, GD_CURL_RC is curl's code).
gd_http() {
  local method=$1 path=$2 out=$3; shift 3
  GD_HEADERS="$gd_tmp/headers"
  GD_STATUS=000
  GD_CURL_ERROR="" GD_CURL_RC=0
  local rc=0
  GD_STATUS=$(curl -sS -X "$method" --connect-timeout 5 --max-time "$GD_TIMEOUT" \
      -H 'Accept: application/json, application/problem+json;q=0.9, */*;q=0.5' \
      "${gd_auth[@]}" -D "$GD_HEADERS" -o "$out" -w '%{http_code}' "$@" \
      "$GRANULARD_URL$path" 2>"$gd_tmp/curl.err") || rc=$?
  GD_CURL_RC=$rc
  if [ "$rc" != 0 ] || [ "$GD_STATUS" = 000 ]; then
    GD_CURL_ERROR=$(tr -d '\r' <"$gd_tmp/curl.err" | head -n 1 | sed 's/^curl: ([0-9]*) //')
    [ -n "$GD_CURL_ERROR" ] || GD_CURL_ERROR="curl exit code $rc"
    return 1
  fi
  return 0
}

gd_unreachable() { gd_die "$GD_EXIT_UNREACHABLE" "cannot reach granulard at $GRANULARD_URL: ${GD_CURL_ERROR}"; }

# gd_api METHOD PATH OUTFILE [curl args...]: like gd_http, but exits with a one-line message
# when the daemon is unreachable (4) or answers an error (3). 304 counts as success.
gd_api() {
  gd_http "$@" || gd_unreachable
  case $GD_STATUS in
    2??|304) return 0 ;;
    *) gd_die "$GD_EXIT_ANSWER" "$(gd_problem_line "$3" "$GD_STATUS")" ;;
  esac
}

# gd_header NAME: a header of the last answer (from GD_HEADERS), empty if absent.
gd_header() {
  tr -d '\r' <"$GD_HEADERS" | awk -v n="$1" 'BEGIN{n=tolower(n)":"} tolower($1)==n {sub(/^[^:]*:[ \t]*/, ""); v=$0} END{print v}'
}

gd_urlpath() {  # percent-encodes one path segment (run ids and names are plain: no jq then)
  if [[ $1 =~ ^[A-Za-z0-9._~-]+$ ]]; then printf '%s' "$1"; else jq -rjn --arg s "$1" '$s | @uri'; fi
}

gd_new_key() {  # a fresh Idempotency-Key
  if [ -r /proc/sys/kernel/random/uuid ]; then cat /proc/sys/kernel/random/uuid
  else printf '%s-%s-%s\n' "$(date +%s)" "$$" "$RANDOM"; fi
}

# ---- runs ----

# gd_exit_for_status STATUS: the exit code a run's status means.
gd_exit_for_status() {
  case $1 in
    succeeded) echo "$GD_EXIT_OK" ;;
    failed) echo "$GD_EXIT_FAILED" ;;
    cancelled) echo "$GD_EXIT_CANCELLED" ;;
    interrupted) echo "$GD_EXIT_INTERRUPTED" ;;
    *) echo "$GD_EXIT_TIMEOUT" ;;
  esac
}
gd_is_terminal() { case $1 in succeeded|failed|cancelled) return 0 ;; *) return 1 ;; esac; }

# gd_run_status ID: GETs the run into "$gd_tmp/run.json", prints its status.
gd_run_status() {
  gd_api GET "/runs/$(gd_urlpath "$1")" "$gd_tmp/run.json"
  jq -r '.status // "unknown"' "$gd_tmp/run.json"
}

# A run (JSON) as one human line: id, status, scenario, model, then progress while it runs;
# once it is done the angles among its summary values (keys ending in _deg, such as
# theta_mean_deg) and its wall time; and the failure reason. Only picks fields: every value
# shown is the daemon's (status --json shows them all).
readonly GD_JQ_RUN_LINE='
  def num: if type == "number" then (. * 1000 | round / 1000 | tostring) else tostring end;
  [ .id, .status, (.scenario // .params.scenario // "-"),
    (.grain_model // .params.grains.model // "-") ]
  + (if (.status == "running" or .status == "queued") and (.progress.fraction? != null)
     then ["\((.progress.fraction * 100 | floor))%"] else [] end)
  + [ (.summary // {}) | to_entries[] | select(.key | endswith("_deg")) | "\(.key)=\(.value | num)" ]
  + (if (.summary.wall_seconds? | type) == "number" then ["wall \(.summary.wall_seconds | num)s"] else [] end)
  + (if (.failure_reason // .failure // "") != ""
     then ["reason: \(.failure_reason // .failure | tostring | gsub("[\r\n]+"; " "))"] else [] end)
  | join("  ")'
gd_run_line() { jq -r "$GD_JQ_RUN_LINE" "$1"; }

# gd_wait_run ID TIMEOUT: polls the run once a second until it is finished; prints its status.
# TIMEOUT 0 waits for ever. Exits 4 if the daemon stays unreachable for 60 s.
gd_wait_run() {
  local id=$1 timeout=$2 start=$SECONDS down_since="" st
  while :; do
    if gd_http GET "/runs/$(gd_urlpath "$id")" "$gd_tmp/run.json"; then
      down_since=""
      case $GD_STATUS in
        2??) st=$(jq -r '.status // "unknown"' "$gd_tmp/run.json")
             if gd_is_terminal "$st"; then echo "$st"; return 0; fi ;;
        *) gd_die "$GD_EXIT_ANSWER" "$(gd_problem_line "$gd_tmp/run.json" "$GD_STATUS")" ;;
      esac
    else
      [ -n "$down_since" ] || down_since=$SECONDS
      [ $((SECONDS - down_since)) -lt 60 ] || gd_unreachable
    fi
    if [ "$timeout" != 0 ] && [ $((SECONDS - start)) -ge "$timeout" ]; then
      echo "${st:-unknown}"; return 0
    fi
    sleep 1
  done
}

# ---- run requests (submit, sweep) ----

# gd_flag_field FLAG: sets GD_FIELD to the request field one of submit's and sweep's own
# flags sets; returns 1 for any other flag: gd_learn_fields looks that one up in the schema.
# shellcheck disable=SC2034  # GD_FIELD is the result, read by the caller
gd_flag_field() {
  case $1 in
    --scenario) GD_FIELD=scenario ;;
    --seed) GD_FIELD=seed ;;
    --preset) GD_FIELD=preset ;;
    *) return 1 ;;
  esac
}
readonly GD_FLAGS_HELP='  --scenario NAME         the scenario (GET /scenarios lists them: drum, heap, ...)
  --seed N                random seed
  --preset NAME           preset the unset fields come from (e.g. quick, paper)
  --NAME VALUE            any field of the scenario by the last part of its name, dashes for
                          underscores, as the daemon lists them (GET /scenarios/SCENARIO), e.g.
                          --model NAME (grains.model), --count N (grains.count),
                          --sim-time T (duration.sim_time), --revolutions R (duration.revolutions),
                          --diameter D (drum.diameter), --omega W (drum.omega),
                          --platform-length P (heap.platform_length)
  --set PATH=VALUE        any field, by dotted path (e.g. --set material.mu=0.3); VALUE is
                          read as JSON when it parses (numbers, true, false), else as a string'

# Flags that are not the scripts' own, as pairs (--NAME VALUE), for gd_learn_fields.
GD_LEARN=()

# gd_learn_fields BODY: sets GD_LEARNED to the PATH=VALUE settings of the GD_LEARN flags,
# each the field of BODY's scenario (every scenario's when BODY names none the daemon knows)
# whose JSON pointer ends in NAME (dashes read as underscores), from GET /scenarios. A name
# no field has, or several have, is a bad command line; so is a daemon that cannot be asked.
gd_learn_fields() {
  GD_LEARNED=()
  [ ${#GD_LEARN[@]} -gt 0 ] || return 0
  local scenario url i flag name path
  scenario=$(jq -r 'if type == "object" then .scenario // "" | tostring else "" end' "$1" 2>/dev/null) || scenario=""
  url=/scenarios
  [ -z "$scenario" ] || url="/scenarios/$(gd_urlpath "$scenario")"
  gd_http GET "$url" "$gd_tmp/schema.json" \
    || gd_usage_error "unknown option ${GD_LEARN[0]}: not one of $gd_prog's own flags, and no daemon at $GRANULARD_URL to learn the scenario's fields from"
  if [ "$GD_STATUS" = 404 ] && [ "$url" != /scenarios ]; then
    gd_http GET /scenarios "$gd_tmp/schema.json" || gd_unreachable
  fi
  case $GD_STATUS in 2??) ;; *) gd_die "$GD_EXIT_ANSWER" "$(gd_problem_line "$gd_tmp/schema.json" "$GD_STATUS")" ;; esac
  for ((i = 0; i < ${#GD_LEARN[@]}; i += 2)); do
    flag=${GD_LEARN[$i]} name=${GD_LEARN[$i]#--}
    path=$(jq -r --arg n "${name//-/_}" '
      [(.scenarios // [.])[].parameters[].pointer | select(split("/") | last == $n) | .[1:] | gsub("/"; ".")]
      | unique | join(" ")' "$gd_tmp/schema.json")
    case $path in
      "") gd_usage_error "unknown option $flag${scenario:+ for scenario $scenario}; GET /scenarios${scenario:+/$scenario} lists the fields, --set PATH=VALUE sets any" ;;
      *" "*) gd_usage_error "$flag could be any of $path; use --set PATH=VALUE" ;;
    esac
    GD_LEARNED+=("$path=${GD_LEARN[$((i + 1))]}")
  done
}

# gd_build_body FILE OUT [PATH=VALUE...]: the request body: FILE ("" for none, - for stdin)
# with each PATH=VALUE set (one jq call). Without settings the file is sent byte for byte.
gd_build_body() {
  local file=$1 out=$2 kv label=${1:-the request}; shift 2
  [ "$label" != - ] || label="the request on stdin"
  if [ "$file" = - ]; then cat >"$gd_tmp/stdin.json"; file="$gd_tmp/stdin.json"; fi
  if [ -n "$file" ] && [ ! -r "$file" ]; then gd_usage_error "cannot read $file"; fi
  if [ $# = 0 ] && [ -n "$file" ]; then cp "$file" "$out"; return; fi
  local pairs=()
  for kv in "$@"; do
    case $kv in *=*) ;; *) gd_usage_error "--set needs PATH=VALUE, got '$kv'" ;; esac
    [ -n "${kv%%=*}" ] || gd_usage_error "--set needs a PATH before '='"
    pairs+=("${kv%%=*}" "${kv#*=}")
  done
  [ -n "$file" ] || { file="$gd_tmp/empty.json"; echo '{}' >"$file"; }
  jq -c 'if type != "object" then error("not an object") else . end
    | reduce range(0; $ARGS.positional | length; 2) as $i (.;
        setpath($ARGS.positional[$i] | split(".");
                ($ARGS.positional[$i + 1] | . as $v | try fromjson catch $v)))' \
    "$file" --args "${pairs[@]}" >"$out" 2>/dev/null \
    || gd_usage_error "$label is not a JSON object, or a --set path goes through a non-object"
}

# gd_post_run BODY KEY [QUERY]: POST /runs with an Idempotency-Key, retrying a request that
# may have reached the daemon but got no answer (dropped connection, timeout: the key makes
# the retry safe); a refused connection is reported at once. The answer lands in
# "$gd_tmp/submitted.json".
gd_post_run() {
  local body=$1 key=$2 query=${3:-} try
  for try in 1 2 3; do
    if gd_http POST "/runs$query" "$gd_tmp/submitted.json" -H 'Content-Type: application/json' \
         -H "Idempotency-Key: $key" --data-binary "@$body"; then
      case $GD_STATUS in
        2??) return 0 ;;
        *) gd_die "$GD_EXIT_ANSWER" "$(gd_problem_line "$gd_tmp/submitted.json" "$GD_STATUS")" ;;
      esac
    fi
    [ "$GD_CURL_RC" != 7 ] || break  # connection refused: nothing was sent, nobody listens
    [ "$try" = 3 ] || sleep 1
  done
  gd_unreachable
}
