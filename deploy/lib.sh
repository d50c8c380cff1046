# Shared by deploy/serve.sh and deploy/test.sh: install the Debian packages
# that are missing (apt-get update only when something is missing), and
# configure + build ./build (RelWithDebInfo: -O2 -g, asserts kept). Sourced,
# not run.

# need_packages PKG...: installs those of PKG that dpkg does not list as
# installed. Runs as root, or through sudo when available.
need_packages() {
  local missing=() p
  for p in "$@"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
      missing+=("$p")
    fi
  done
  if [ ${#missing[@]} -eq 0 ]; then
    return 0
  fi
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
      sudo=(sudo)
    else
      echo "deploy: missing packages ${missing[*]}, and not root (no sudo)" >&2
      return 1
    fi
  fi
  echo "deploy: installing ${missing[*]}" >&2
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
    --no-install-recommends "${missing[@]}" >&2
}

# need_commands CMD:PKG...: installs PKG for each CMD not on the PATH. Used for
# tools (node, npm, wrk) that may come from elsewhere than Debian's packages
# (a NodeSource nodejs ships npm itself; Debian's npm package would conflict).
need_commands() {
  local pkgs=() cp
  for cp in "$@"; do
    command -v "${cp%%:*}" >/dev/null 2>&1 || pkgs+=("${cp#*:}")
  done
  if [ ${#pkgs[@]} -gt 0 ]; then
    need_packages "${pkgs[@]}"
  fi
}

# What the build needs (Debian 12 names).
TUMBLER_BUILD_PACKAGES=(build-essential cmake pkg-config libmicrohttpd-dev libcjson-dev
  libsqlite3-dev libgsl-dev libpng-dev libcurl4-openssl-dev
  librsvg2-dev fonts-dejavu-core)

# The HTTP fuzz ctest (tests/ci_fuzz): clang with the libFuzzer runtime and
# clang's OpenMP (Debian 12 names).
TUMBLER_FUZZ_PACKAGES=(clang libclang-rt-14-dev libomp-dev)
# What tests/slurm needs: a single-node Slurm started by the test itself.
TUMBLER_SLURM_PACKAGES=(slurm-wlm munge)

# build_tumbler [TARGET...]: configure ./build (RelWithDebInfo, tests on) and build
# the targets (all when none is given) with every core.
build_tumbler() {
  local jobs
  jobs=$(nproc 2>/dev/null || echo 2)
  cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTUMBLER_TESTS=ON >build/cmake.log 2>&1 ||
    { cat build/cmake.log >&2; return 1; }
  if [ $# -gt 0 ]; then
    local t args=()
    for t in "$@"; do args+=(--target "$t"); done
    cmake --build build -j"$jobs" "${args[@]}"
  else
    cmake --build build -j"$jobs"
  fi
}
