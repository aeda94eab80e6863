#!/usr/bin/env bash
# Prints the path of a working Python 3.13 (the Python bpy 5.1 and newer are built for),
# building one only where none is found. Progress goes to stderr, the path to stdout:
#   PY313=$(tools/python313.sh)
#   tools/python313.sh --find-only   # exit 3, building nothing, when none is found
#
# Tried in order, the first that runs (`-c 'import sys'` succeeding with version 3.13):
#   $PYTHON313; `python3.13` on PATH (a pyenv shim fails unless 3.13 is selected, so it is
#   tried, never trusted); the cached build below; pyenv's versions; /usr/local, /usr.
# None found: Debian 13's (trixie) source package of python3.13, fetched with apt-get
# through a private apt configuration (the system's sources and lists untouched),
# configured with a prefix and --without-ensurepip, built with the system's compiler and
# libraries (make -j<cores>: 7 CPU-minutes, about 4 minutes on two idle cores), installed,
# then pip from the registry's wheel (fetched by the pip of the Python 3.11 that runs the
# rest of `make`). Tried on 2026-12-24 on Debian 12: python3.13 3.13.5 from trixie.
# The build is cached outside the clone, so a fresh clone on this machine reuses it:
#   ${XDG_CACHE_HOME:-~/.cache}/lucy-live/python3.13 (delete it to build again).
set -euo pipefail

CACHE="${XDG_CACHE_HOME:-$HOME/.cache}/lucy-live/python3.13"
PIP_VERSION="${PIP_VERSION:-25.3}"
say() { echo "python3.13: $*" >&2; }

works() {
  [ -n "$1" ] && "$1" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 13))' >/dev/null 2>&1
}

candidates=()
[ -n "${PYTHON313:-}" ] && candidates+=("$PYTHON313")
command -v python3.13 >/dev/null 2>&1 && candidates+=("$(command -v python3.13)")
candidates+=("$CACHE/bin/python3.13")
for p in $(ls -d "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.13*/bin/python3.13 2>/dev/null | sort -rV); do
  candidates+=("$p")
done
candidates+=(/usr/local/bin/python3.13 /usr/bin/python3.13)

for candidate in "${candidates[@]}"; do
  if works "$candidate"; then
    say "using $candidate ($("$candidate" -c 'import sys; print(sys.version.split()[0])'))"
    echo "$candidate"
    exit 0
  fi
  [ -e "$candidate" ] && say "$candidate does not run here; trying the next"
done

if [ "${1:-}" = --find-only ]; then
  say "none found: make will build Debian 13's python3.13 into $CACHE"
  exit 3
fi

# --- None found: build Debian 13's python3.13 ---------------------------------------------
for tool in apt-get dpkg-source gcc make; do
  command -v "$tool" >/dev/null 2>&1 || {
    say "no Python 3.13 found, and building one needs $tool (Debian/Ubuntu: apt-get," \
      "dpkg-dev, build-essential). Install Python 3.13, or set PYTHON313=/path/to/python3.13."
    exit 1
  }
done
PIP_OF="${PIP_OF:-python3.11}"
work="$CACHE.build"
rm -rf "$work" "$CACHE"
mkdir -p "$work/apt/lists/partial" "$work/apt/archives/partial" "$work/src"
log="$work/build.log"
step() { say "[$1/6] $2 (log: $log)"; }
fail() {
  say "failed: $1; the last lines of $log:"
  tail -n 25 "$log" >&2
  exit 1
}

step 1 "fetching Debian 13's source package of python3.13 with apt-get"
cat >"$work/apt/sources.list" <<'EOF'
deb-src [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian trixie main
EOF
apt_options=(
  -o "Dir::Etc::SourceList=$work/apt/sources.list" -o "Dir::Etc::SourceParts=/dev/null"
  -o "Dir::State::Lists=$work/apt/lists" -o "Dir::Cache::Archives=$work/apt/archives"
  -o "Dir::State::Status=/var/lib/dpkg/status" -o "APT::Sandbox::User=$(id -un)"
)
apt-get "${apt_options[@]}" -qq update >>"$log" 2>&1 || fail "apt-get update (trixie deb-src)"
(cd "$work/src" && apt-get "${apt_options[@]}" -qq source python3.13) >>"$log" 2>&1 ||
  fail "apt-get source python3.13"
source_dir=$(find "$work/src" -maxdepth 1 -mindepth 1 -type d -name 'python3.13-*' | head -n 1)
[ -n "$source_dir" ] || fail "no python3.13-* directory after apt-get source"

step 2 "configuring $(basename "$source_dir") with prefix $CACHE"
mkdir -p "$work/obj"
# A static libpython (configure's default): the interpreter runs from its prefix without
# LD_LIBRARY_PATH, and bpy, an extension module, needs no libpython of its own.
(cd "$work/obj" && "$source_dir/configure" --prefix="$CACHE" --without-ensurepip) \
  >>"$log" 2>&1 || fail "configure"

cores=$(nproc 2>/dev/null || echo 2)
step 3 "compiling with make -j$cores (7 CPU-minutes: about 4 minutes on two idle cores)"
(cd "$work/obj" && make -j"$cores") >>"$log" 2>&1 &
build=$!
started=$SECONDS
while kill -0 "$build" 2>/dev/null; do
  sleep 15
  kill -0 "$build" 2>/dev/null &&
    say "      compiling: $((SECONDS - started)) s, $(find "$work/obj" -name '*.o' | wc -l) objects"
done
wait "$build" || fail "make"

step 4 "installing into $CACHE"
(cd "$work/obj" && make install) >>"$log" 2>&1 || fail "make install"
works "$CACHE/bin/python3.13" || fail "the installed python3.13 does not run"
"$CACHE/bin/python3.13" -c 'import ssl, zlib, ctypes, bz2, lzma, sqlite3' >>"$log" 2>&1 ||
  fail "python3.13 built without a module pip or bpy needs (Debian: libssl-dev zlib1g-dev \
libffi-dev libbz2-dev liblzma-dev libsqlite3-dev)"

step 5 "fetching pip $PIP_VERSION's wheel from the registry"
"$PIP_OF" -m pip download --quiet --no-deps --only-binary=:all: -d "$work" "pip==$PIP_VERSION" \
  >>"$log" 2>&1 || fail "pip download pip==$PIP_VERSION (with $PIP_OF)"
wheel=$(ls "$work"/pip-*.whl | head -n 1)

step 6 "installing pip from $(basename "$wheel")"
"$CACHE/bin/python3.13" "$wheel/pip" install --quiet --no-index "$wheel" >>"$log" 2>&1 ||
  fail "pip install from the wheel"
rm -rf "$work/src" "$work/obj" "$work/apt"  # the log stays
say "built $CACHE/bin/python3.13 ($("$CACHE/bin/python3.13" -c 'import sys; print(sys.version.split()[0])'))"
echo "$CACHE/bin/python3.13"
