#!/usr/bin/env bash
# Builds demdoe's own LIGGGHTS 3.8.0: Debian's upstream source tarball (verified by SHA-256),
# our small patches (solver/dem/native/patches/*.patch) and our C++ styles
# (solver/dem/native/*.cpp|*.h: bond_style parallel and friends), cached outside the work tree.
#
# Usage: bash scripts/build_liggghts.sh [--print-key] [--print-binary] [--force]
#   DEMDOE_LIGGGHTS_MPI=1   build against Debian's OpenMPI instead of the serial MPI stubs
#   DEMDOE_CACHE=DIR        cache root (default ${XDG_CACHE_HOME:-$HOME/.cache}/demdoe)
#   DEMDOE_BUILD_JOBS=N     parallel make jobs (default: number of cores)
#   DEMDOE_KEEP_BUILD=1     keep the build tree next to the binary (for debugging)
#
# The binary lands in $DEMDOE_CACHE/liggghts/<key>/lmp_demdoe, where <key> hashes the source
# tarball's SHA-256, every patch and C++ source of ours, the build flavour and RECIPE below;
# solver/dem/binary.py computes the same key. A re-run for an existing key does nothing.
set -euo pipefail

# Bump when the build steps or flags below change, and keep solver/dem/binary.py in step
# (tests/dem/test_native_build.py checks that both agree).
RECIPE=3
SRC_SHA256=c18721d9a870c5170f03b91e4f1ffe13335c66ed1f0ff2c64ebd3be91c37867a
SRC_TARBALL=liggghts_3.8.0+repack1.orig.tar.xz
SRC_DIRNAME=LIGGGHTS-PUBLIC-3.8.0

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
native="$here/solver/dem/native"

print_key=0 print_binary=0 force=0
for arg in "$@"; do
  case "$arg" in
    --print-key) print_key=1 ;;
    --print-binary) print_binary=1 ;;
    --force) force=1 ;;
    *) echo "build_liggghts.sh: unknown option $arg" >&2; exit 2 ;;
  esac
done

flavour=serial
[ "${DEMDOE_LIGGGHTS_MPI:-0}" = 1 ] && flavour=mpi
cache_root="${DEMDOE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/demdoe}/liggghts"

# --- cache key ----------------------------------------------------------------------------
# One line per input, files in byte order of their path relative to native/.
key_material() {
  echo "recipe $RECIPE"
  echo "source $SRC_SHA256"
  echo "flavour $flavour"
  (cd "$native" && find . -type f \( -name '*.cpp' -o -name '*.h' -o -name '*.patch' \) \
      -printf '%P\n' | LC_ALL=C sort | while read -r f; do
    echo "file $f $(sha256sum < "$f" | cut -d' ' -f1)"
  done)
}
key="$(key_material | sha256sum | cut -c1-16)"
dest="$cache_root/$key"
binary="$dest/lmp_demdoe"

if [ "$print_key" -eq 1 ]; then echo "$key"; exit 0; fi
if [ "$print_binary" -eq 1 ]; then echo "$binary"; exit 0; fi

if [ "$force" -eq 0 ] && [ -x "$binary" ]; then
  echo "liggghts: up to date ($binary)"
  exit 0
fi

sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
log() { echo "liggghts: $*"; }
die() { echo "liggghts: ERROR: $*" >&2; exit 1; }

mkdir -p "$cache_root"
# One build at a time per cache (setup.sh may run in parallel in CI).
exec 9>"$cache_root/.lock"
flock 9
if [ "$force" -eq 0 ] && [ -x "$binary" ]; then
  log "up to date ($binary, built by a concurrent run)"
  exit 0
fi

# --- build dependencies (apt-get only for what is missing) ---------------------------------
need=(build-essential dpkg-dev xz-utils)
[ "$flavour" = mpi ] && need+=(libopenmpi-dev openmpi-bin)
missing=()
for p in "${need[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
apt_updated=0
if [ "${#missing[@]}" -gt 0 ]; then
  log "installing build dependencies: ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -qq
  apt_updated=1
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
fi

# --- source tarball through Debian's source package ----------------------------------------
src_cache="$cache_root/src"
tarball="$src_cache/$SRC_TARBALL"
have_deb_src() {
  grep -rqsE '^[[:space:]]*(deb-src[[:space:]]|Types:.*deb-src)' \
    /etc/apt/sources.list /etc/apt/sources.list.d/ 2>/dev/null
}
fetch_source() {
  if ! have_deb_src; then
    # shellcheck disable=SC1091
    codename="$(. /etc/os-release && echo "${VERSION_CODENAME:-bookworm}")"
    log "adding a deb-src entry for Debian $codename main"
    "${sudo_cmd[@]}" tee /etc/apt/sources.list.d/demdoe-deb-src.sources >/dev/null <<EOF
# Added by demdoe scripts/build_liggghts.sh: source packages (apt-get source liggghts).
Types: deb-src
URIs: http://deb.debian.org/debian
Suites: $codename
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
    apt_updated=0
  fi
  if [ "$apt_updated" -eq 0 ]; then
    "${sudo_cmd[@]}" apt-get update -qq || die "apt-get update failed"
  fi
  mkdir -p "$src_cache"
  # The Debian patch tarball may be gone from the mirror; only the upstream tarball matters.
  (cd "$src_cache" && apt-get source --download-only liggghts >"$src_cache/apt-source.log" 2>&1) \
    || log "apt-get source reported errors (see $src_cache/apt-source.log); checking the tarball"
  [ -f "$tarball" ] || die "apt-get source did not deliver $SRC_TARBALL (see $src_cache/apt-source.log)"
}
if [ ! -f "$tarball" ]; then
  log "downloading the LIGGGHTS source package"
  fetch_source
fi
got="$(sha256sum "$tarball" | cut -d' ' -f1)"
if [ "$got" != "$SRC_SHA256" ]; then
  mv -f "$tarball" "$tarball.bad"
  die "$SRC_TARBALL has SHA-256 $got, expected $SRC_SHA256 (moved to $tarball.bad)"
fi

# --- build ----------------------------------------------------------------------------------
mkdir -p "$dest"
work="$(mktemp -d "$dest/build.XXXXXX")"
trap 'rm -rf "$work"' EXIT
start=$(date +%s)
log "building ($flavour) in $work"
tar -xJf "$tarball" -C "$work"
tree="$work/$SRC_DIRNAME"
[ -d "$tree/src" ] || die "unexpected tarball layout: no $SRC_DIRNAME/src"
for p in "$native"/patches/*.patch; do
  patch -s -p1 -d "$tree" < "$p" || die "patch $(basename "$p") does not apply"
done
cp "$native"/*.cpp "$native"/*.h "$tree/src/"
# dump_mesh_vtk needs VTK, which we do not build against.
rm -f "$tree"/src/dump_mesh_vtk.cpp "$tree"/src/dump_mesh_vtk.h
# Our bond loop at -O3 (inlined, unrolled 3-vectors), without fused multiply-adds so that
# its AVX2 clone computes what the baseline does, bit for bit, and without errno from sqrt
# so that four square roots are one vector instruction (IEEE sqrt is exact either way); the
# engine keeps its own -O2, so the bonded and unbonded benchmark decks differ only by our
# code (docs/liggghts-build.md).
for mk in "$tree/src/MAKE/Makefile.serial" "$tree/src/MAKE/Makefile.mpi"; do
  printf '\n# demdoe\nbond_parallel.o: CCFLAGS += -O3 -ffp-contract=off -fno-math-errno\n' >> "$mk"
done
jobs="${DEMDOE_BUILD_JOBS:-$(nproc)}"
buildlog="$dest/build.log"
{
  make -C "$tree/src" yes-molecule
  if [ "$flavour" = serial ]; then
    make -C "$tree/src/STUBS"
    make -C "$tree/src" -j"$jobs" serial
  else
    # Makefile.mpi asks for VTK (-DLAMMPS_VTK, vtk-6.2 paths); we build without it
    make -C "$tree/src" -j"$jobs" mpi LMP_INC="-DLAMMPS_GZIP" VTK_INC= VTK_PATH= VTK_LIB=
  fi
} >"$buildlog" 2>&1 || { tail -n 30 "$buildlog" >&2; die "build failed (full log: $buildlog)"; }
built="$tree/src/lmp_$flavour"
[ -x "$built" ] || die "build finished without $built (log: $buildlog)"
cp "$built" "$binary.tmp"
mv -f "$binary.tmp" "$binary"
seconds=$(( $(date +%s) - start ))
{
  key_material
  echo "built $(date -u +%Y-%m-%dT%H:%M:%SZ) in ${seconds}s with $(g++ --version | head -n1)"
} > "$dest/build-info.txt"
if [ "${DEMDOE_KEEP_BUILD:-0}" = 1 ]; then
  rm -rf "$dest/tree" && mv "$tree" "$dest/tree"
fi
log "built $binary in ${seconds}s"
