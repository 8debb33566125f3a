#!/usr/bin/env bash
# Installs and builds the web dashboard (frontend/), idempotently; the API serves the build
# (frontend/dist) at /.
#   bash scripts/frontend.sh           npm packages (from package-lock.json) and the build
#   bash scripts/frontend.sh --dev     also Debian's chromium (the end-to-end tests drive it)
#   bash scripts/frontend.sh --test    --dev, then eslint and the unit and component tests (Vitest; the
#                                      client's tests start a real `demdoe serve`, with Python
#                                      from $DEMDOE_PYTHON or .venv)
# Needs Node.js >= 20.19 with npm. Each step is skipped when its inputs have not changed.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here/frontend"
dev=0; test=0
for arg in "$@"; do
  case "$arg" in
    --dev) dev=1 ;;
    --test) dev=1; test=1 ;;
    *) echo "frontend.sh: unknown option $arg" >&2; exit 2 ;;
  esac
done
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)

if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "frontend: installing nodejs and npm (apt)"
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq nodejs npm >/dev/null
fi
node -e 'const [a,b]=process.versions.node.split(".").map(Number); process.exit(a>20||(a===20&&b>=19)?0:1)' || {
  echo "frontend: the dashboard's build (Vite 8) needs Node.js >= 20.19, found $(node --version)" >&2
  exit 1; }

if [ "$dev" -eq 1 ] && ! command -v chromium >/dev/null; then
  echo "frontend: installing chromium (apt) for the end-to-end tests"
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq chromium >/dev/null
fi

# --- npm packages, exactly as locked ------------------------------------------------------
lock="$(sha256sum package-lock.json | cut -d' ' -f1)"
if [ ! -f node_modules/.demdoe-lock ] || [ "$(cat node_modules/.demdoe-lock)" != "$lock" ]; then
  echo "frontend: npm ci"
  PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error
  echo "$lock" > node_modules/.demdoe-lock
fi

# --- the build (frontend/dist) ---------------------------------------------------------------
src="$(cat package-lock.json index.html vite.config.ts tsconfig.json \
        $(find src -type f | sort) | sha256sum | cut -d' ' -f1)"
if [ ! -f dist/.demdoe-src ] || [ "$(cat dist/.demdoe-src)" != "$src" ]; then
  echo "frontend: npm run build"
  nice -n 10 npm run build --silent
  echo "$src" > dist/.demdoe-src
fi

if [ "$test" -eq 1 ]; then
  echo "== eslint"
  nice -n 10 npm run lint --silent
  echo "== vitest"
  npm test --silent
fi
echo "frontend: ok (frontend/dist)"
