#!/usr/bin/env bash
# Checks the system libraries the bpy module needs to render headless (EGL from Mesa);
# installs them with apt-get when they are missing and we are root.
set -eu
if ! command -v python3.11 >/dev/null 2>&1 && [ -z "${PYTHON:-}" ]; then
  echo "Lucy Live needs Python 3.11 (the version bpy 4.5 and 5.0 are built for)." >&2
  exit 1
fi
missing=()
for lib in libEGL.so.1 libGL.so.1 libX11.so.6 libXi.so.6 libXxf86vm.so.1 libXfixes.so.3 \
           libXrender.so.1 libxkbcommon.so.0 libSM.so.6; do
  ldconfig -p | grep -q "$lib" || missing+=("$lib")
done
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
