# Shared by tools/test and tools/demo: install what is missing (Debian 12, apt), configure, build.
# shellcheck shell=bash

# Packages the build, the tests and the tools need. Keep in sync with the README.
AWARE_APT_PACKAGES=(cmake g++ make libeigen3-dev catch2 ccache python3 liblzf-dev python3-matplotlib python3-numpy
                    libmsgpack-cxx-dev python3-can python3-msgpack slurm-wlm munge)

aware_log() { printf '[aware] %s\n' "$*" >&2; }

# Installs only the packages that are not installed yet; does nothing (and needs no network) when
# everything is present, so it is safe to run every time.
aware_install_deps() {
  local missing=()
  local p
  for p in "${AWARE_APT_PACKAGES[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
  if [ ${#missing[@]} -eq 0 ]; then
    return 0
  fi
  aware_log "installing missing Debian packages: ${missing[*]}"
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
      sudo=(sudo)
    else
      aware_log "error: not root and no sudo; install as root: apt-get install ${missing[*]}"
      return 1
    fi
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo[@]}" apt-get update -qq
  "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# The npm peers of the interop tests (tests/interop/package.json: the official @mcap/core reader and
# writer) into tests/interop/node_modules. Node.js comes with these machines; where `node` is missing
# Debian's nodejs and npm are installed. A registry that cannot be reached is a warning: the interop
# test then skips and says why.
aware_install_npm() {
  local dir=tests/interop
  if [ -d "$dir/node_modules/@mcap/core" ]; then
    return 0
  fi
  if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    aware_log "installing Debian's nodejs and npm for the MCAP interop test"
    local sudo=()
    [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1 && sudo=(sudo)
    DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends nodejs npm ||
      { aware_log "warning: cannot install nodejs/npm; the MCAP interop test will skip"; return 0; }
  fi
  aware_log "installing the npm peers of the interop tests ($dir/package.json)"
  (cd "$dir" && timeout 300 npm install --no-audit --no-fund --loglevel=error >/dev/null) ||
    aware_log "warning: npm install failed (registry unreachable?); the MCAP interop test will skip"
}

# aware_build PRESET: configure (once) and build with the named CMake preset.
aware_build() {
  local preset=$1
  cmake --preset "$preset" >/dev/null
  cmake --build --preset "$preset"
}
