#!/usr/bin/env bash
# Runs the already-built Vulkan checks on whatever device a machine has, with
# no Rust toolchain or network there.
#
#   scripts/device-check.sh pack DIR   (here) copy the release obsdet binary,
#                                      the vulkan and fault test binaries and
#                                      the frames
#   scripts/device-check.sh run DIR    (there) print the devices, run the
#                                      vk == cpu tests and a short profile
# The machine needs a Vulkan loader (libvulkan.so.1) and a driver: where
# `ldconfig -p | grep libvulkan` prints nothing, unpack Debian's libvulkan1
# there first (dpkg -x libvulkan1_*.deb /; ldconfig).
set -euo pipefail
mode=${1:?usage: device-check.sh pack|run DIR}
dir=${2:?usage: device-check.sh pack|run DIR}
root=$(cd "$(dirname "$0")/.." && pwd)

case "$mode" in
pack)
    cd "$root"
    cargo build --release --quiet
    mkdir -p "$dir/data/cameras" "$dir/shared/data"
    for t in vulkan faults; do
        bin=$(cargo test --release --no-run --test "$t" --message-format=json 2>/dev/null |
            sed -n 's/.*"executable":"\([^"]*\)".*/\1/p' | tail -n 1)
        cp "$bin" "$dir/$t-tests"
    done
    cp target/release/obsdet "$dir/"
    cp data/milk_cartoon_depth_mm.png "$dir/data/"
    cp data/cameras/*.toml "$dir/data/cameras/"
    [ -d ../shared/data ] && cp -r ../shared/data/. "$dir/shared/data/"
    cp "$0" "$dir/device-check.sh"
    echo "packed into $dir"
    ;;
run)
    cd "$dir"
    ./obsdet info
    # The tests look for ../shared/data from their manifest dir; run them
    # where the packed layout matches (data/ and shared/data/ side by side).
    ./vulkan-tests --test-threads 1 2>&1 || echo "vulkan tests FAILED"
    ./faults-tests --test-threads 1 2>&1 || echo "fault tests FAILED"
    for b in vk-k1 vk-k2 vk-k3 vk-fast vk-full cpu-multi cpu cpu-full; do
        OBSDET_VK_PROFILE=1 ./obsdet detect data/milk_cartoon_depth_mm.png --camera data/cameras/milk_cartoon_depth_mm.toml \
            --backend "$b" --profile
    done
    k=shared/data/kinect
    ./obsdet bench "$k/milk_cartoon_depth_mm.png" "$k/tum_depth.png" "$k/grabber_depth_mm.tiff" \
        --cameras data/cameras --backends cpu-multi,cpu,cpu-full,vk-k1,vk-k2,vk-k3,vk-fast,vk-full --repeat 3 --out bench-out
    # The full definition on the LiDAR scans, GPU against CPU.
    for s in shared/data/lidar/*.bin; do
        for b in cpu-full vk-full; do
            OBSDET_VK_PROFILE=1 ./obsdet detect "$s" --backend "$b" --profile
        done
    done
    ;;
*)
    echo "usage: device-check.sh pack|run DIR" >&2
    exit 2
    ;;
esac
