#!/usr/bin/env bash
# HTTP benchmark of `tumbler serve` with wrk on loopback: requests per second
# and p99 latency of GET /jobs/{id} and POST /jobs, with idle workers and with
# every worker busy on a long job. Builds nothing: give it the binary.
#   tests/bench/http/run.sh [build/tumbler]
# Environment: DURATION (10s), CONNS (32), THREADS (2), WORKERS (2),
#   SYNCHRONOUS (full | normal: the daemon's SQLite synchronous mode; full is
#   the daemon's default), SERVE_ARGS (more `tumbler serve` flags, e.g.
#   "--worker-sched idle --http-threads 2"),
#   LONG_REVS / LONG_CELLS (the busy jobs; default 100000 revolutions at 256
#   cells, about 145 s each on the reference machine: longer than the phase).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin=$(realpath "${1:-build/tumbler}")
DURATION=${DURATION:-10s}
CONNS=${CONNS:-32}
THREADS=${THREADS:-2}
WORKERS=${WORKERS:-2}
SYNCHRONOUS=${SYNCHRONOUS:-full}
SERVE_ARGS=${SERVE_ARGS:-}
LONG_REVS=${LONG_REVS:-100000}
LONG_CELLS=${LONG_CELLS:-256}
[ -x "$bin" ] || { echo "no tumbler binary at $bin" >&2; exit 2; }
if ! command -v wrk >/dev/null; then
  if [ "$(id -u)" -eq 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get update -qq && apt-get install -y -qq wrk >&2
  else
    echo "wrk is missing: apt-get install wrk" >&2; exit 2
  fi
fi
export REPORT_LUA="$here/report.lua"

tmp=$(mktemp -d /tmp/tumbler-bench-XXXXXX)
pid=
cleanup() {
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  fi
  pid=
}
trap 'cleanup; rm -rf "$tmp"' EXIT

start() { # start NAME: a fresh daemon on a fresh database
  local name=$1
  rm -f "$tmp/$name".db*
  "$bin" serve --listen 127.0.0.1:0 --db "$tmp/$name.db" --workers "$WORKERS" \
    --max-queue 10000000 --synchronous "$SYNCHRONOUS" $SERVE_ARGS >"$tmp/$name.out" 2>"$tmp/$name.err" &
  pid=$!
  for _ in $(seq 200); do
    port=$(sed -n 's|^listening on http://127.0.0.1:\([0-9]*\)$|\1|p' "$tmp/$name.out")
    [ -n "$port" ] && break
    kill -0 "$pid" 2>/dev/null || { cat "$tmp/$name.err" >&2; exit 1; }
    sleep 0.05
  done
  [ -n "$port" ] || { echo "daemon did not start" >&2; exit 1; }
  base="http://127.0.0.1:$port"
}

scene() { # scene LABEL REVS CELLS [OUTPUTS]
  printf '{"engine":"geometric","label":"%s","container":{"shape":"circle","radius":0.1},"fill":{"level":0.3},"material":{"dynamic_angle":60,"static_angle":52},"rotation":{"direction":"cw","revolutions":%s},"resolution":{"cells":%s},"initial":{"layout":"side_by_side"},"outputs":%s,"seed":1}' "$1" "$2" "$3" "${4:-[\"interface\",\"efficiency\"]}"
}

submit() { # submit JSON -> prints the job id
  curl -sf "$base/jobs" -H 'Content-Type: application/json' -d "$1" |
    sed -n 's/.*"jobID" *: *"\([^"]*\)".*/\1/p'
}

wait_state() { # wait_state ID STATE TIMEOUT_S
  local t=0
  while [ "$t" -lt $(($3 * 10)) ]; do
    curl -sf "$base/jobs/$1" | grep -q "\"status\" *: *\"$2\"" && return 0
    sleep 0.1; t=$((t + 1))
  done
  echo "job $1 did not reach $2 in $3 s" >&2; return 1
}

seed() { # 100 small finished jobs, so the store is not empty; prints one id
  local id
  for i in $(seq 100); do id=$(submit "$(scene "bench-seed-$i" 2 32)"); done
  wait_state "$id" successful 120
  echo "$id"
}

results=()
bench() { # bench PHASE NAME URL [wrk args...]
  local phase=$1 name=$2 url=$3; shift 3
  echo "== $phase: $name  (wrk -t$THREADS -c$CONNS -d$DURATION --latency $* $url)"
  local out
  out=$(wrk -t"$THREADS" -c"$CONNS" -d"$DURATION" --latency "$@" "$url")
  echo "$out" | sed -n '/Latency Distribution/,/requests in/p'
  local line; line=$(echo "$out" | grep '^RESULT')
  echo "$line"
  results+=("$(printf '%-5s %-16s %s load1=%s' "$phase" "$name" "${line#RESULT }" "$(cut -d' ' -f1 /proc/loadavg)")")
}

health() { curl -s "$base/health"; echo; }

commits() { # group commits so far: count, writes carried, mean seconds
  curl -s "$base/metrics" | awk '
    /^tumbler_store_commit_seconds_count/ {n = $2}
    /^tumbler_store_commit_seconds_sum/ {s = $2}
    /^tumbler_store_commit_ops_total/ {o = $2}
    END {if (n > 0) printf "group commits: %d carrying %d writes (%.1f per commit), mean %.2f ms\n", n, o, o / n, 1000 * s / n}'
}

echo "tumbler HTTP bench: $(nproc) cores, workers=$WORKERS, synchronous=$SYNCHRONOUS${SERVE_ARGS:+, $SERVE_ARGS}, $(date -u +%FT%TZ), load average $(cut -d' ' -f1-3 /proc/loadavg)"

# Idle workers.
start idle
id=$(seed)
health
bench idle "GET /jobs/{id}" "$base/jobs/$id" -s "$REPORT_LUA"
bench idle "POST /jobs" "$base/jobs" -s "$here/post.lua"
health
commits
cleanup

# Every worker busy with a long job.
start busy
id=$(seed)
long=()
for w in $(seq "$WORKERS"); do long+=("$(submit "$(scene "bench-long-$w" "$LONG_REVS" "$LONG_CELLS" '["efficiency"]')")"); done
for l in "${long[@]}"; do wait_state "$l" running 30; done
health
bench busy "GET /jobs/{id}" "$base/jobs/$id" -s "$REPORT_LUA"
bench busy "POST /jobs" "$base/jobs" -s "$here/post.lua"
health
commits
for l in "${long[@]}"; do
  curl -sf "$base/jobs/$l" | grep -q '"status" *: *"running"' || echo "warning: long job $l no longer running: the busy phase was partly idle" >&2
done
cleanup

echo
echo "summary (synchronous=$SYNCHRONOUS${SERVE_ARGS:+ $SERVE_ARGS}, -t$THREADS -c$CONNS -d$DURATION, load average now $(cut -d' ' -f1-3 /proc/loadavg)):"
printf '%s\n' "${results[@]}"
