#!/usr/bin/env bash
# Installs robcal and its first-party plugins under one prefix:
#   DIR/bin/robcal
#   DIR/lib/robcal/plugins/librobcal_*.so   (searched by robcal as <exe dir>/../lib/robcal/plugins)
# `cargo install --path host` installs only the binary: cargo does not install cdylibs.
#
# Usage: scripts/install.sh --root DIR [--debug] [--no-build] [--target-dir DIR]
#   --root DIR        installation prefix (required)
#   --debug           install the debug build instead of the release build
#   --no-build        install what is already built (do not run cargo)
#   --target-dir DIR  cargo's target directory (default: $CARGO_TARGET_DIR or ./target)
set -euo pipefail

usage() {
    sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}

root=""
profile="release"
build=1
workspace="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
target_dir="${CARGO_TARGET_DIR:-$workspace/target}"
while [ $# -gt 0 ]; do
    case "$1" in
        --root) [ $# -ge 2 ] || usage; root="$2"; shift 2 ;;
        --debug) profile="debug"; shift ;;
        --no-build) build=0; shift ;;
        --target-dir) [ $# -ge 2 ] || usage; target_dir="$2"; shift 2 ;;
        -h|--help) usage ;;
        *) echo "install.sh: unknown argument \`$1\`" >&2; usage ;;
    esac
done
[ -n "$root" ] || { echo "install.sh: --root DIR is required" >&2; usage; }

# The first-party plugins: every workspace crate under plugins/ that builds a cdylib.
packages=()
for manifest in "$workspace"/plugins/*/Cargo.toml; do
    if grep -q '"cdylib"' "$manifest"; then
        packages+=("$(sed -n 's/^name *= *"\(.*\)"/\1/p' "$manifest" | head -n 1)")
    fi
done
[ ${#packages[@]} -gt 0 ] || { echo "install.sh: no plugin crate found under plugins/" >&2; exit 1; }

if [ "$build" = 1 ]; then
    args=(build --manifest-path "$workspace/Cargo.toml" --target-dir "$target_dir" -p robcal)
    for p in "${packages[@]}"; do args+=(-p "$p"); done
    [ "$profile" = release ] && args+=(--release)
    cargo "${args[@]}"
fi

case "$(uname -s)" in
    Darwin) prefix="lib"; suffix=".dylib" ;;
    MINGW*|MSYS*|CYGWIN*) prefix=""; suffix=".dll" ;;
    *) prefix="lib"; suffix=".so" ;;
esac
out="$target_dir/$profile"
exe="$out/robcal"
[ -f "$exe" ] || exe="$out/robcal.exe"
[ -f "$exe" ] || { echo "install.sh: $out/robcal is not built (run without --no-build)" >&2; exit 1; }

mkdir -p "$root/bin" "$root/lib/robcal/plugins"
install -m 755 "$exe" "$root/bin/"
for p in "${packages[@]}"; do
    lib="$out/${prefix}${p//-/_}${suffix}"
    # `cargo test` leaves cdylibs only in deps/.
    [ -f "$lib" ] || lib="$out/deps/${prefix}${p//-/_}${suffix}"
    [ -f "$lib" ] || { echo "install.sh: $lib is not built (run without --no-build)" >&2; exit 1; }
    install -m 644 "$lib" "$root/lib/robcal/plugins/"
done
echo "installed $root/bin/$(basename "$exe") and ${#packages[@]} plugins in $root/lib/robcal/plugins"
