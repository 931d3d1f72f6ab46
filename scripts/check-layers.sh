#!/usr/bin/env bash
# The layers of oramg and what each may import (README, "Layout"), checked
# by grep: a `use`, a path or a doc link against the direction fails.
#
#   core        oramg-core: nothing of the project (and no std/alloc)
#   executors   oramg-cpu-ref, oramg-cuda: core only
#   engine      oramg::{pipeline, mesh, rigs, gpu}: core, executors
#   io          oramg::io: + engine
#   acquisition oramg::{scan, motor, live, probe, rigspec}: + io
#   products    oramg::{survey, traverse, render, color, coverage, sim}: + acquisition
#   cli         src/main.rs, src/cli: anything; the library never imports it
#                and no library module depends on clap, anyhow, indicatif or
#                ctrlc. Inside the CLI a command module does not import
#                another command's module: shared pieces live in the helper
#                modules (args, closing, export, motor_args, output, progress,
#                recording, report, rigargs).
#
# Usage: scripts/check-layers.sh [ROOT] (default: the repository).
set -uo pipefail
root="${1:-$(dirname "$0")/..}"
cd "$root" || exit 2
failed=0
# forbid DIR_OR_FILES… -- PATTERN WHY: fails on any line matching PATTERN.
forbid() {
  local why="${*: -1}" pattern="${*: -2:1}"
  local files=("${@:1:$#-2}")
  local hits
  hits=$(grep -rnE "$pattern" "${files[@]}" 2>/dev/null)
  if [ -n "$hits" ]; then
    echo "layers: $why:"
    echo "$hits" | head -20
    failed=1
  fi
}

forbid core/src 'oramg_cpu_ref|oramg_cuda|oramg_ffi|oramg::' \
  "oramg-core imports nothing of the project"
forbid cpu-ref/src cuda/src 'oramg_ffi|oramg::|oramg_cpu_ref::.*cuda' \
  "the executors import only oramg-core (and the CPU reference)"

lib_files() { # the library modules of one layer
  for m in "$@"; do
    [ -f "src/$m.rs" ] && echo "src/$m.rs"
    [ -d "src/$m" ] && echo "src/$m"
  done
}
engine=(pipeline mesh rigs gpu)
io=(io)
acquisition=(scan motor live probe rigspec)
products=(survey traverse render color coverage sim)
alt() { local IFS='|'; echo "$*"; }

mapfile -t f < <(lib_files "${engine[@]}")
forbid "${f[@]}" "crate::($(alt "${io[@]}" "${acquisition[@]}" "${products[@]}"))\\b" \
  "the engine imports no io, acquisition or product module"
mapfile -t f < <(lib_files "${io[@]}")
forbid "${f[@]}" "crate::($(alt "${acquisition[@]}" "${products[@]}"))\\b" \
  "io imports no acquisition or product module"
mapfile -t f < <(lib_files "${acquisition[@]}")
forbid "${f[@]}" "crate::($(alt "${products[@]}"))\\b" \
  "acquisition imports no product module"
mapfile -t f < <(lib_files "${engine[@]}" "${io[@]}" "${acquisition[@]}" "${products[@]}")
f+=(src/lib.rs)
forbid "${f[@]}" 'crate::cli\b|\b(clap|anyhow|indicatif|ctrlc)::|use (clap|anyhow|indicatif|ctrlc)\b' \
  "the library neither imports the CLI nor depends on clap, anyhow, indicatif or ctrlc"

# Every library module is in a layer (a new one must be placed).
for m in $(sed -n 's/^pub mod \([a-z_]*\);/\1/p' src/lib.rs); do
  case " ${engine[*]} ${io[*]} ${acquisition[*]} ${products[*]} " in
    *" $m "*) ;;
    *) echo "layers: src/lib.rs: module $m is in no layer (scripts/check-layers.sh)"; failed=1 ;;
  esac
done

helpers=(args closing export motor_args output progress recording report rigargs traversing)
commands=()
for file in src/cli/*.rs; do
  m=$(basename "$file" .rs)
  case " mod ${helpers[*]} " in *" $m "*) ;; *) commands+=("$m") ;; esac
done
for file in src/cli/*.rs; do
  m=$(basename "$file" .rs)
  [ "$m" = mod ] && continue
  others=()
  for c in "${commands[@]}"; do [ "$c" != "$m" ] && others+=("$c"); done
  [ ${#others[@]} -gt 0 ] || continue
  forbid "$file" "super::($(alt "${others[@]}"))::" \
    "src/cli/$m.rs imports another command's module (move the shared part to a helper)"
done

if [ "$failed" -ne 0 ]; then
  exit 1
fi
echo "layers: every import follows core → executors → engine → io → acquisition → products → cli"
