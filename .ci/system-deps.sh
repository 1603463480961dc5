#!/usr/bin/env bash
# Debian packages the project needs: Mesa's software EGL for off-screen MuJoCo
# rendering, tcmalloc for faster CPU training, chromium for the browser test of
# the viewer (driven by playwright from PyPI, never `playwright install`).
# Installs what is missing when
# run as root; otherwise says what to install.
set -euo pipefail
packages=(libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 libtcmalloc-minimal4 chromium)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[[ ${#missing[@]} -eq 0 ]] && exit 0
if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null; then
  echo "installing Debian packages: ${missing[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  echo "warning: missing Debian packages ${missing[*]}; install them with apt-get (needs root)" >&2
fi
