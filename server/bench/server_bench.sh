#!/usr/bin/env bash
# Server overhead, batching gain and session memory of embertd (docs/benchmarks.md, ## Server).
# usage: server/bench/server_bench.sh MODEL_DIR [BUILD_DIR] [OUT_DIR]
set -euo pipefail
MODEL="$1"
BUILD="${2:-build}"
OUT="${3:-/tmp/embert-server-bench}"
THREADS="${THREADS:-2}"
# OpenMP threads sleep between steps instead of spinning (see docs/benchmarks.md)
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
mkdir -p "$OUT"
EMBERTD="$BUILD/bin/embertd"
EMBERT="$BUILD/bin/embert"

# start embertd with extra flags; sets PID and waits until it serves
start() {
  rm -f "$OUT/ready" "$OUT/embertd.sock"
  "$EMBERTD" --model-dir "$MODEL" --threads "$THREADS" --listen "unix:$OUT/embertd.sock" \
    --listen 127.0.0.1:0 --ready-file "$OUT/ready" --log-level warn "$@" 2>>"$OUT/embertd.log" &
  PID=$!
  for _ in $(seq 1 600); do [ -f "$OUT/ready" ] && break; sleep 0.1; done
  TCP="$(sed -n 2p "$OUT/ready")"
}
stop() { kill -TERM "$PID"; wait "$PID"; }
rss_kib() { awk '/VmRSS/ {print $2}' "/proc/$PID/status"; }

STEPS="${STEPS:-10}"
# overhead: one session, no batching, over the Unix socket and TCP loopback
start --max-batch 1
"$EMBERT" bench server --server "unix:$OUT/embertd.sock" --sessions 1 --steps "$STEPS" --warmup 2 --full --json "$OUT/one_unix.json"
stop
start --max-batch 1
"$EMBERT" bench server --server "$TCP" --sessions 1 --steps "$STEPS" --warmup 2 --full --json "$OUT/one_tcp.json"
stop
# batching: 8 concurrent sessions with --max-batch 1, then 8
for B in 1 8; do
  start --max-batch "$B" --max-queue-delay-us 5000
  "$EMBERT" bench server --server "unix:$OUT/embertd.sock" --sessions 8 --steps "$STEPS" --warmup 1 --full --json "$OUT/eight_batch$B.json"
  stop
done
# memory: RSS and accounted bytes with N stepped sessions held open
N="${SESSIONS_FOR_MEMORY:-64}"
start
before=$(rss_kib)
"$EMBERT" bench server --server "unix:$OUT/embertd.sock" --sessions "$N" --steps 2 --warmup 0 --keep-sessions --json "$OUT/memory.json"
after=$(rss_kib)
echo "{\"sessions\": $N, \"rss_before_kib\": $before, \"rss_after_kib\": $after}" > "$OUT/memory_rss.json"
stop
cat "$OUT"/*.json
