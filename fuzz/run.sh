#!/usr/bin/env bash
# Fuzzes one reader: seeds from fuzz/seeds and the shared frames, then
# `cargo fuzz run` for RUNS executions (default 1000000) on stable Rust
# (no sanitizer: the readers hold no unsafe code; libFuzzer still catches
# panics, hangs and allocations beyond -rss_limit_mb / -malloc_limit_mb).
#   fuzz/run.sh pcd|png16|tiff16|camera|lzf|orientations|ros_msgs [RUNS]
set -euo pipefail
target=${1:?usage: fuzz/run.sh pcd|png16|tiff16|camera|lzf|orientations|ros_msgs [RUNS]}
runs=${2:-1000000}
fuzz=$(cd "$(dirname "$0")" && pwd)
shared="$fuzz/../../shared/data"
corpus="$fuzz/corpus/$target"
mkdir -p "$corpus"
cp "$fuzz/seeds/$target/"* "$corpus/"
case "$target" in
pcd) cp "$shared"/*/*.pcd "$corpus/" 2>/dev/null || true ;;
png16) cp "$shared"/kinect/*depth*.png "$shared"/stereo/*disparity*.png "$corpus/" 2>/dev/null || true ;;
tiff16) cp "$shared"/kinect/*depth*.tiff "$corpus/" 2>/dev/null || true ;;
camera) for f in "$fuzz"/../data/cameras/*.toml; do { printf '\000'; cat "$f"; } > "$corpus/$(basename "$f")"; done ;;
esac
cd "$fuzz"
cargo fuzz run -O -s none "$target" "$corpus" -- -runs="$runs" -max_len=65536 \
    -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10 -print_final_stats=1
