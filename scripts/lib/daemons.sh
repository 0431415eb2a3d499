# Sourced by scripts/demo and scripts/evaluate: starts embertd and embert-sim on Unix sockets in
# a fresh run folder and waits until both serve; stops them on exit.
#   start_daemons BIN MODEL ALFRED SIM_RENDER_THREADS
# sets RUN_DIR, AGENT_SOCK, SIM_SOCK; EMBERT_AGENT_THREADS (default 1) sets embertd --threads,
# EMBERT_AGENT_FLAGS adds embertd flags (e.g. "--recovery-max-objects 2");
# messages go to stderr, prefixed with $LOG_PREFIX.
pids=()
RUN_DIR=""
stop_daemons() {
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  [[ -n "$RUN_DIR" ]] && rm -rf "$RUN_DIR"
}

start_daemons() {
  local bin="$1" model="$2" alfred="$3" render_threads="$4"
  RUN_DIR="$(mktemp -d /tmp/embert-run.XXXXXX)"
  AGENT_SOCK="unix:$RUN_DIR/embertd.sock"
  SIM_SOCK="unix:$RUN_DIR/embert-sim.sock"
  trap stop_daemons EXIT
  local agent_flags=()
  read -r -a agent_flags <<<"${EMBERT_AGENT_FLAGS:-}"
  "$bin/embertd" --model "$model" --listen "$AGENT_SOCK" --threads "${EMBERT_AGENT_THREADS:-1}" "${agent_flags[@]}" \
    --ready-file "$RUN_DIR/embertd.ready" 2>"$RUN_DIR/embertd.log" &
  pids+=($!)
  "$bin/embert-sim" serve --listen "$SIM_SOCK" --alfred "$alfred" --render-threads "$render_threads" \
    --ready-file "$RUN_DIR/embert-sim.ready" 2>"$RUN_DIR/embert-sim.log" &
  pids+=($!)
  # both write their ready file once health reports SERVING
  local name
  for name in embertd embert-sim; do
    for _ in $(seq 1 300); do
      [[ -f "$RUN_DIR/$name.ready" ]] && break
      if ! kill -0 "${pids[0]}" 2>/dev/null || ! kill -0 "${pids[1]}" 2>/dev/null; then
        echo "${LOG_PREFIX:-}a daemon exited early:" >&2
        cat "$RUN_DIR/embertd.log" "$RUN_DIR/embert-sim.log" >&2
        return 1
      fi
      sleep 0.1
    done
    [[ -f "$RUN_DIR/$name.ready" ]] || { echo "${LOG_PREFIX:-}$name did not start" >&2; cat "$RUN_DIR/$name.log" >&2; return 1; }
    echo "${LOG_PREFIX:-}$name serving on $(head -1 "$RUN_DIR/$name.ready")" >&2
  done
}
