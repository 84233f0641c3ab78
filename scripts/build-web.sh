#!/usr/bin/env bash
# Builds the browser dashboard: the dashboard crate to
# wasm32-unknown-unknown with Debian's rustc-web (rustup's wasm32 target is not
# available here, see docs/platform.md, 'WebAssembly'), then wasm-bindgen, into the directory
# `quadmpc serve` serves. Installs what it needs and caches it outside the clone.
#
#   scripts/build-web.sh            # build into dashboard/web/dist/
#   QUADMPC_WEB_DIR=DIR scripts/build-web.sh
#
# Environment:
#   QUADMPC_WEB_DIR           output directory (default dashboard/web/dist)
#   QUADMPC_WASM_TARGET_DIR   cargo target dir of the wasm build
#                             (default $CARGO_TARGET_DIR/wasm, else target/wasm)
#   QUADMPC_TOOLS             where wasm-bindgen-cli is installed (default ~/.cache/quadmpc)
#   QUADMPC_WEB_PROFILE       cargo profile, release (default) or dev
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${QUADMPC_WEB_DIR:-$root/dashboard/web/dist}"
wasm_target="${QUADMPC_WASM_TARGET_DIR:-${CARGO_TARGET_DIR:-$root/target}/wasm}"
tools="${QUADMPC_TOOLS:-$HOME/.cache/quadmpc}"
profile="${QUADMPC_WEB_PROFILE:-release}"
step() { echo "== build-web: $*"; }
seconds() { echo $(( $(date +%s) - $1 )); }

# 1. Debian's Rust for the web: rustc with the wasm32 target, its std source
#    (std is rebuilt with -Zbuild-std), LLVM's WebAssembly backend and the
#    linker /usr/bin/rust-lld points to.
packages=(rustc-web cargo-web rust-web-src rust-web-llvm lld-22)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    t=$(date +%s)
    step "installing ${missing[*]}"
    if [ "$(id -u)" -ne 0 ]; then
        echo "error: missing Debian packages ${missing[*]}; run: sudo apt-get install -y ${missing[*]}" >&2
        exit 1
    fi
    apt-get install -y --no-install-recommends "${missing[@]}" \
        || { apt-get update && apt-get install -y --no-install-recommends "${missing[@]}"; }
    step "packages installed in $(seconds "$t") s"
fi

# 2. wasm-bindgen-cli at exactly the version of the wasm-bindgen crate in Cargo.lock.
version="$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' "$root/Cargo.lock")"
if [ -z "$version" ]; then
    echo "error: no wasm-bindgen in $root/Cargo.lock; run cargo generate-lockfile" >&2
    exit 1
fi
bindgen="$tools/bin/wasm-bindgen"
if [ ! -x "$bindgen" ] || [ "$("$bindgen" --version)" != "wasm-bindgen $version" ]; then
    t=$(date +%s)
    step "installing wasm-bindgen-cli $version into $tools (3-10 min on 2 cores)"
    # Not --locked: a locked dependency of it is missing from the registry mirror.
    cargo install wasm-bindgen-cli --version "=$version" --root "$tools" --force
    step "wasm-bindgen-cli installed in $(seconds "$t") s"
fi

# 3. The dashboard crate as a cdylib for wasm32. Debian's cargo and rustc are
#    named explicitly: otherwise rustup's proxies win and lack the target.
t=$(date +%s)
step "building quadmpc-dashboard for wasm32-unknown-unknown ($profile) in $wasm_target"
profile_flag=(--profile "$profile")
profile_dir="$profile"
[ "$profile" = dev ] && profile_dir=debug
(
    cd "$root"
    env -u RUSTUP_TOOLCHAIN -u CARGO_BUILD_TARGET \
        RUSTC=/usr/bin/rustc RUSTDOC=/usr/bin/rustdoc RUSTC_BOOTSTRAP=1 \
        CARGO_TARGET_DIR="$wasm_target" \
        CARGO_PROFILE_RELEASE_DEBUG=false \
        /usr/bin/cargo rustc "${profile_flag[@]}" -Zbuild-std=std,panic_abort \
        --target wasm32-unknown-unknown -p quadmpc-dashboard --lib --crate-type cdylib
)
step "wasm built in $(seconds "$t") s"

# 4. JS bindings + the page.
t=$(date +%s)
wasm="$wasm_target/wasm32-unknown-unknown/$profile_dir/quadmpc_dashboard.wasm"
mkdir -p "$out"
"$bindgen" --target web --no-typescript --out-dir "$out" --out-name quadmpc_dashboard "$wasm"
cp "$root/dashboard/web/index.html" "$out/index.html"
# Served instead of the wasm to clients that take gzip (quadmpc serve).
gzip -9 --keep --force "$out/quadmpc_dashboard_bg.wasm"
step "wasm-bindgen in $(seconds "$t") s; $out:"
ls -l "$out"
