#!/usr/bin/env bash
# Checks the system libraries the bpy module needs to render headless (EGL from Mesa), and
# the one the NDI runtime needs (Avahi's client); installs them with apt-get when they are
# missing and we are root. `check_system.sh python3.13` also checks what building a
# Python 3.13 needs, where none is found (tools/python313.sh).
set -eu
# `check_system.sh python3.13` (the Blender 5.3 venv's set-up): tools/python313.sh finds a
# Python 3.13 that runs, else builds Debian 13's python3.13, which needs a compiler,
# dpkg-source and the headers of the libraries pip and bpy need from Python (ssl, zlib,
# ffi, bz2, lzma, sqlite). Only that venv needs it: `make demo` does not ask.
if [ "${1:-}" = python3.13 ] && ! "$(dirname "$0")/python313.sh" --find-only >/dev/null 2>&1; then
  build_packages=(build-essential dpkg-dev libssl-dev zlib1g-dev libffi-dev libbz2-dev
    liblzma-dev libsqlite3-dev libreadline-dev libncurses-dev uuid-dev)
  absent=()
  for package in "${build_packages[@]}"; do
    dpkg -s "$package" >/dev/null 2>&1 || absent+=("$package")
  done
  if [ ${#absent[@]} -gt 0 ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
      echo "No Python 3.13 here; building one needs ${absent[*]}: installing with apt-get ..." >&2
      apt-get update -qq
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${absent[@]}"
    else
      echo "No Python 3.13 here (Blender 5.3's bpy needs it). Install one, set" \
           "PYTHON313=/path/to/python3.13, or install ${absent[*]} so make can build it." >&2
      exit 1
    fi
  fi
fi
if ! command -v python3.11 >/dev/null 2>&1 && [ -z "${PYTHON:-}" ]; then
  echo "Lucy Live needs Python 3.11 (the version bpy 4.5 and 5.0 are built for)." >&2
  exit 1
fi
missing=()
for lib in libEGL.so.1 libGL.so.1 libX11.so.6 libXi.so.6 libXxf86vm.so.1 libXfixes.so.3 \
           libXrender.so.1 libxkbcommon.so.0 libSM.so.6; do
  ldconfig -p | grep -q "$lib" || missing+=("$lib")
done
# The NDI runtime of the `ndi` extra (ndi-python's libndi.so) links Avahi's client. It is
# optional: when missing and not root, say so and go on (the NDI test then skips, naming it).
ndi_missing=()
for lib in libavahi-client.so.3 libavahi-common.so.3; do
  ldconfig -p | grep -q "$lib" || ndi_missing+=("$lib")
done
if [ ${#ndi_missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "NDI output needs ${ndi_missing[*]}: installing libavahi-client3 with apt-get ..." >&2
    # Optional: a machine without a package mirror goes on without NDI (its test skips).
    { apt-get update -qq &&
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libavahi-client3 libavahi-common3; } ||
      echo "NDI output: could not install libavahi-client3; lucy-live[ndi] will not import." >&2
  else
    echo "NDI output (the ndi extra) needs ${ndi_missing[*]} (Debian: libavahi-client3);" \
         "without them lucy-live[ndi] does not import." >&2
  fi
fi
[ ${#missing[@]} -eq 0 ] && exit 0
echo "bpy needs these system libraries, missing here: ${missing[*]}" >&2
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "Installing them with apt-get ..." >&2
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libegl1 libegl-mesa0 libgl1 \
    libgl1-mesa-dri libx11-6 libxi6 libxxf86vm1 libxfixes3 libxrender1 libxkbcommon0 libsm6
else
  echo "Install them with your package manager (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri" \
       "libx11-6 libxi6 libxxf86vm1 libxfixes3 libxrender1 libxkbcommon0 libsm6)." >&2
  exit 1
fi
