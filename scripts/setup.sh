#!/usr/bin/env bash
# Installs everything demdoe needs on a Debian machine, idempotently:
#   system packages (apt-get), a virtual environment in .venv, the Python packages.
# Usage: bash scripts/setup.sh [--dev]     (--dev adds the test tools)
# Re-running is cheap: each step checks whether it is already done.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
dev=0
for arg in "$@"; do
  case "$arg" in
    --dev) dev=1 ;;
    *) echo "setup.sh: unknown option $arg" >&2; exit 2 ;;
  esac
done

sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)

# --- system packages --------------------------------------------------------------------
# redis-server: `demdoe up` (and the demo's dashboard) start a local Redis when none answers
apt_packages=(python3 python3-venv python3-dev build-essential git ca-certificates redis-server)
# the tests also check docker-compose.yml with Debian's compose client (no engine needed)
[ "$dev" -eq 1 ] && apt_packages+=(docker-compose)
missing=()
for p in "${apt_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# A Python that is not Debian's (pyenv, say) brings its own venv; only ask apt when needed.
if ! python3 -c 'import venv, ensurepip' 2>/dev/null || [ "${#missing[@]}" -gt 0 ]; then
  if [ "${#missing[@]}" -gt 0 ]; then
    echo "setup: installing system packages: ${missing[*]}"
    "${sudo_cmd[@]}" apt-get update -qq
    DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
  fi
fi

# --- virtual environment ----------------------------------------------------------------
venv="${DEMDOE_VENV:-$here/.venv}"
if [ ! -x "$venv/bin/python" ]; then
  echo "setup: creating virtual environment $venv"
  python3 -m venv "$venv"
fi
py="$venv/bin/python"
"$py" -c 'import sys; assert sys.version_info[:2] == (3, 11), sys.version' || {
  echo "setup: demdoe needs Python 3.11 in $venv" >&2; exit 1; }

extras=""
[ "$dev" -eq 1 ] && extras="[dev]"
stamp="$venv/.demdoe-installed$extras"
want="$(sha256sum pyproject.toml | cut -d' ' -f1)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "setup: installing Python packages (demdoe$extras)"
  "$py" -m pip install -q --upgrade pip >/dev/null
  "$py" -m pip install -q -e ".$extras"
  echo "$want" > "$stamp"
fi
# --- our LIGGGHTS build (cached outside the work tree) ------------------------------------
if [ -f scripts/build_liggghts.sh ] && [ "${DEMDOE_SKIP_LIGGGHTS:-0}" != 1 ]; then
  bash scripts/build_liggghts.sh
fi
# --- the web dashboard (frontend/dist, served by the API at /) ----------------------------
if [ "${DEMDOE_SKIP_DASHBOARD:-0}" != 1 ]; then
  if [ "$dev" -eq 1 ]; then bash scripts/frontend.sh --dev; else bash scripts/frontend.sh; fi
fi
echo "setup: ok ($venv)"
