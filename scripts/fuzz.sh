#!/usr/bin/env bash
# Fuzzing: builds the libFuzzer targets (src/*/fuzz/fuzz_*.cpp) with clang++ -fsanitize=fuzzer,address,undefined
# into build_fuzz/ and runs each for SECONDS (default 60) on a fresh copy of its committed seed corpus
# (src/PKG/fuzz/corpus/), the targets in parallel (one per core). Prints libFuzzer's final stats (executions)
# per target and exits non-zero on any crash, sanitizer report, leak, timeout or out-of-memory; the input
# that triggered it is kept in build_fuzz/runs/TARGET/artifacts/ (replay: build_fuzz/PKG/TARGET FILE).
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]      e.g. scripts/fuzz.sh 600 fuzz_map_loader
#
# Limits: -rss_limit_mb=2048 and -malloc_limit_mb=256 (inputs are a few KB: no legitimate reading of them
# needs a 256 MB allocation, so a declared size that makes one is reported), -timeout=10 s per input.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
SECONDS_PER_TARGET=60
if [[ $# -gt 0 && "$1" =~ ^[0-9]+$ ]]; then SECONDS_PER_TARGET="$1"; shift; fi
OUT="$ROOT/build_fuzz"
mkdir -p "$OUT"

declare -A PACKAGE_OF
for src in src/*/fuzz/fuzz_*.cpp; do
  target="$(basename "$src" .cpp)"
  PACKAGE_OF[$target]="$(basename "$(dirname "$(dirname "$src")")")"
done
targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then mapfile -t targets < <(printf '%s\n' "${!PACKAGE_OF[@]}" | sort); fi
for t in "${targets[@]}"; do
  [[ -n "${PACKAGE_OF[$t]:-}" ]] || { echo "[fuzz] unknown target '$t' (have: ${!PACKAGE_OF[*]})" >&2; exit 2; }
done
command -v clang++ >/dev/null || { echo "[fuzz] clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2; exit 2; }

printf '\033[1;34m[fuzz]\033[0m building %s into build_fuzz/\n' "${targets[*]}"
for pkg in $(for t in "${targets[@]}"; do echo "${PACKAGE_OF[$t]}"; done | sort -u); do
  cmake -S "src/$pkg/fuzz" -B "$OUT/$pkg" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=None \
    >"$OUT/$pkg.configure.log" 2>&1 || { cat "$OUT/$pkg.configure.log" >&2; echo "[fuzz] FAILED: configure $pkg" >&2; exit 1; }
  cmake --build "$OUT/$pkg" -j"$(nproc)" >"$OUT/$pkg.build.log" 2>&1 \
    || { tail -40 "$OUT/$pkg.build.log" >&2; echo "[fuzz] FAILED: build $pkg" >&2; exit 1; }
done

run() {  # target: fuzz it for SECONDS_PER_TARGET from a fresh copy of its seeds
  local t="$1" pkg="${PACKAGE_OF[$1]}"
  local dir="$OUT/runs/$t"
  rm -rf "$dir" && mkdir -p "$dir/artifacts"
  cp -r "src/$pkg/fuzz/corpus" "$dir/corpus"
  local dict=()
  [[ -f "src/$pkg/fuzz/$t.dict" ]] && dict=(-dict="$ROOT/src/$pkg/fuzz/$t.dict")
  local rc=0
  (cd "$dir" && "$OUT/$pkg/$t" -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb=2048 -malloc_limit_mb=256 \
     -timeout=10 -print_final_stats=1 -artifact_prefix="$dir/artifacts/" "${dict[@]}" corpus) >"$dir/fuzz.log" 2>&1 || rc=$?
  echo "$rc" >"$dir/rc"
}

printf '\033[1;34m[fuzz]\033[0m running each target for %s s\n' "$SECONDS_PER_TARGET"
running=0
for t in "${targets[@]}"; do
  if [[ $running -ge $(nproc) ]]; then wait -n; running=$((running - 1)); fi
  run "$t" &
  running=$((running + 1))
done
wait
status=0
for t in "${targets[@]}"; do
  rc="$(cat "$OUT/runs/$t/rc" 2>/dev/null || echo '?')"
  log="$OUT/runs/$t/fuzz.log"
  execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  cov="$(grep -o 'cov: [0-9]*' "$log" | tail -1 || true)"
  units="$(find "$OUT/runs/$t/corpus" -type f | wc -l)"
  artifacts="$(find "$OUT/runs/$t/artifacts" -type f | wc -l)"
  if [[ "$rc" != 0 || $artifacts -ne 0 ]]; then
    status=1
    printf '\033[1;31m[fuzz] %s FAILED\033[0m (exit %s, %s executions); report:\n' "$t" "$rc" "${execs:-?}"
    grep -v '^"' "$log" | grep -A60 -m1 -E '==ERROR|ERROR: libFuzzer|runtime error|^SUMMARY|deadly signal|out-of-memory|timeout' >&2 \
      || tail -60 "$log" >&2
    find "$OUT/runs/$t/artifacts" -type f -printf '[fuzz] input kept: %p\n' >&2
  else
    printf '\033[1;32m[fuzz] %s ok\033[0m: %s executions in %s s, %s, corpus %s units (log build_fuzz/runs/%s/fuzz.log)\n' \
      "$t" "${execs:-?}" "$SECONDS_PER_TARGET" "${cov:-cov ?}" "$units" "$t"
  fi
done
exit "$status"
