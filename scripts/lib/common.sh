# Shared by scripts/demo and scripts/test: install what is missing, configure
# and build. Sourced, not run. Idempotent: a second run installs nothing and
# rebuilds only what changed.

# Debian 12 packages the project builds, tests and plots with.
OBMS_PACKAGES=(
  build-essential cmake ninja-build pkg-config ccache
  libboost-dev libeigen3-dev libsqlite3-dev sqlite3 libspdlog-dev
  nlohmann-json3-dev libcli11-dev libtomlplusplus-dev libssl-dev libsystemd-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang-14 libclang-rt-14-dev python3-matplotlib
  chromium mosquitto mosquitto-clients libmosquitto-dev openssl
  libfastrtps-dev libfastcdr-dev cyclonedds-dev cyclonedds-tools libzstd-dev liblz4-dev libturbojpeg0-dev
)

obms_root() { cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd; }

# ccache (when installed) keys on paths relative to the checkout, so a second
# clone of the same commit (CI) reuses the objects of the first.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(obms_root)}"
export CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-1}"

# Installs the packages that are not installed yet (needs root and apt-get).
obms_install_deps() {
  local missing=()
  for p in "${OBMS_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then return 0; fi
  echo "installing: ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# Node and npm for the interop tests with published clients (the Foxglove
# bridge's, tests/foxglove): Debian's nodejs and npm unless a node with npm
# is already installed (e.g. from NodeSource), then the pinned packages of
# each tests/*/package-lock.json (npm ci; again only when the lock changed).
obms_install_node() {
  if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    echo "installing: nodejs npm"
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends nodejs npm
  fi
  local root; root="$(obms_root)"
  local lock
  for lock in "$root"/tests/*/package-lock.json; do
    [ -f "$lock" ] || continue
    local dir; dir="$(dirname "$lock")"
    if [ ! -f "$dir/node_modules/.package-lock.json" ] || [ "$lock" -nt "$dir/node_modules/.package-lock.json" ]; then
      (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
    fi
  done
}

# obms_build BUILD_DIR [extra cmake args...]: configure (once) and build.
obms_build() {
  local dir="$1"; shift
  local root; root="$(obms_root)"
  if [ ! -f "$root/$dir/build.ninja" ]; then
    cmake -S "$root" -B "$root/$dir" -G Ninja "$@"
  fi
  cmake --build "$root/$dir" --parallel "$(nproc)"
}
