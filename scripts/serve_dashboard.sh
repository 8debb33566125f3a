#!/usr/bin/env bash
# Leaves the dashboard being served after the demo: `demdoe up` (API and dashboard on one
# port, a simulation and an analysis worker, beat; a local Redis if none answers) in the
# background, on a SQLite database of its own under out/dashboard/, with an admin API key to
# sign in with. Run again, it stops the server it started before and starts a fresh one.
#   bash scripts/serve_dashboard.sh          # start (port DEMDOE_DEMO_PORT, default 8000)
#   bash scripts/serve_dashboard.sh --stop   # stop it
# Exit 1 with one line if the port is taken by something else or the server does not
# answer within 60 s (its log says why).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
venv="${DEMDOE_VENV:-$here/.venv}"
dir="${DEMDOE_DEMO_DASHBOARD:-$here/out/dashboard}"
port="${DEMDOE_DEMO_PORT:-8000}"
pidfile="$dir/demdoe-up.pid"
mkdir -p "$dir"

stop() {
  [ -f "$pidfile" ] || return 0
  pid="$(cat "$pidfile")"
  if kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid"
    for _ in $(seq 1 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    kill -0 "$pid" 2>/dev/null && kill -KILL "$pid"
  fi
  rm -f "$pidfile"
}

stop
[ "${1:-}" = "--stop" ] && { echo "dashboard: stopped"; exit 0; }

answers() { "$venv/bin/python" - "$1" <<'EOF'
import sys, urllib.request
try:
    with urllib.request.urlopen(sys.argv[1], timeout=1) as r:
        sys.exit(0 if r.status == 200 else 1)
except OSError:
    sys.exit(1)
EOF
}

url="http://127.0.0.1:$port"
if answers "$url/health"; then
  echo "dashboard: error: something already answers on port $port (set DEMDOE_DEMO_PORT)" >&2
  exit 1
fi
export DEMDOE_DATABASE_URL="sqlite:///$dir/demdoe.db"
export DEMDOE_RUNS_ROOT="$dir/runs"
# a key to sign in with: made once, kept (only its hash is in the database)
if [ ! -s "$dir/api-key.txt" ]; then
  (umask 077; "$venv/bin/demdoe" apikey create --owner demo --role admin --label demo \
    > "$dir/api-key.txt")
fi
nohup "$venv/bin/demdoe" up --port "$port" > "$dir/demdoe-up.log" 2>&1 &
echo $! > "$pidfile"
for _ in $(seq 1 300); do
  answers "$url/health" && break
  if ! kill -0 "$(cat "$pidfile")" 2>/dev/null; then
    echo "dashboard: error: demdoe up stopped (see $dir/demdoe-up.log)" >&2
    rm -f "$pidfile"; exit 1
  fi
  sleep 0.2
done
if ! answers "$url/health"; then
  echo "dashboard: error: no answer from $url in 60 s (see $dir/demdoe-up.log)" >&2
  stop; exit 1
fi
echo "dashboard: served at $url/ (sign in with the key in $dir/api-key.txt;" \
  "stop: bash scripts/serve_dashboard.sh --stop)"
