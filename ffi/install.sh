#!/usr/bin/env bash
# Builds liboramg (static and shared) and installs it with oramg.h and a
# pkg-config file under PREFIX (default: ./dist).
#   ffi/install.sh [PREFIX]
set -euo pipefail
cd "$(dirname "$0")/.."
prefix=$(realpath -m "${1:-dist}")
cargo build --release -p oramg-ffi
version=$(grep -m1 '^version' Cargo.toml | cut -d'"' -f2)
mkdir -p "$prefix/lib/pkgconfig" "$prefix/include"
cp target/release/liboramg.a target/release/liboramg.so "$prefix/lib/"
cp ffi/include/oramg.h "$prefix/include/"
sed -e "s|@PREFIX@|$prefix|" -e "s|@VERSION@|$version|" ffi/oramg.pc.in > "$prefix/lib/pkgconfig/oramg.pc"
echo "installed liboramg $version under $prefix"
