#!/usr/bin/env bash
# Fuzzes every reader with libFuzzer (clang from Debian), seeded with the project's own valid
# files: bash tools/fuzz.sh [SECONDS_PER_HARNESS=600] [harness ...]. Not part of CI. Needs the
# release build (its `sinter` makes the seed packing, checkpoint and result). Findings land in
# build/fuzz/findings/<harness>/; turn each into a file under tests/fuzz/<harness>/ (run by
# test_fuzz_regressions in CI).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
harnesses=("$@")
[ ${#harnesses[@]} -gt 0 ] || harnesses=(study params configuration checkpoint result)
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz --target $(printf 'fuzz_%s ' "${harnesses[@]}")

sinter=build/release/app/sinter
seeds=build/fuzz/seeds
rm -rf "$seeds" && mkdir -p "$seeds"/{study,params,configuration,checkpoint,result}
cp studies/*.json studies/examples/*.json "$seeds/study/"
cp fuzz/params.json "$seeds/params/"
printf '{"material": {"contact_eta": 1.1}, "stop": {"density": 0.7}}' > "$seeds/params/p2.json"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$sinter" pack --quiet --n 100 --density 0.556 --z0 5 --seed 1 --out "$work/p.sinp" 2>/dev/null
"$sinter" pack --quiet --n 100 --density 0.556 --z0 5 --seed 1 --out "$work/p.xyz" 2>/dev/null
# The harnesses append the SHA-256 trailer themselves: seed them with the body.
head -c -32 "$work/p.sinp" > "$seeds/configuration/p.sinp.body"
cp "$work/p.xyz" "$seeds/configuration/"
"$sinter" simulate --packing "$work/p.sinp" --params fuzz/params.json --out "$work/s.csv" \
  --checkpoint "$work/c.ckpt" 2>/dev/null
head -c -32 "$work/c.ckpt" > "$seeds/checkpoint/c.ckpt.body"
"$sinter" campaign run-one --params fuzz/params.json --packing "$work/p.sinp" --dir "$work/run" 2>/dev/null
cp "$work/run/result.json" "$seeds/result/"

for h in "${harnesses[@]}"; do
  corpus=build/fuzz/corpus/$h findings=build/fuzz/findings/$h
  mkdir -p "$corpus" "$findings"
  echo "== fuzz_$h for ${seconds}s"
  # -rss_limit_mb: the size limits are in the GiB; the fuzzer must not find "big input = OOM".
  nice -n 19 build/fuzz/fuzz/fuzz_$h "$corpus" "$seeds/$h" -max_total_time="$seconds" \
    -artifact_prefix="$findings/" -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 > build/fuzz/$h.log 2>&1 &
  pid=$!
  wait $pid || true
  rm -f /dev/shm/sinter-fuzz-$pid.*  # the harness's input file (fuzz/readers.hpp)
  grep -E "^#[0-9]+[[:space:]]+(DONE|INITED)|stat::|ERROR|Test unit written" build/fuzz/$h.log || true
done
