#!/usr/bin/env bash
# Fuzz every parser tubemorph exposes to files from elsewhere, one target
# at a time, each for SECONDS (default 60), with libFuzzer under
# `cargo +nightly fuzz` (cargo install cargo-fuzz). Seeds come from
# tests/data and from small files the release binary writes. Crashes land
# in fuzz/artifacts/TARGET/; minimize one with
#   cargo +nightly fuzz tmin TARGET fuzz/artifacts/TARGET/crash-…
# then add it to tests/data/bad/ with a regression test.
#
#   tools/fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-60}
shift || true
all=(mesh_obj mesh_ply mesh_stl mesh_off mesh_gltf mesh_glb scene target polyline
     check_pc2 check_exr check_png check_glb rig_cache shard_record)
targets=("${@:-${all[@]}}")
[ ${#targets[@]} -eq 0 ] && targets=("${all[@]}")

corpus=fuzz/corpus
seed() { # seed TARGET FILE...
    mkdir -p "$corpus/$1"
    local t=$1; shift
    for f in "$@"; do
        [ -f "$f" ] && head -c 65536 "$f" > "$corpus/$t/seed-$(basename "$f")"
    done
    return 0
}
if [ ! -d "$corpus" ]; then
    bin=${TUBEMORPH_BIN:-target/release/tubemorph}
    [ -n "${TUBEMORPH_BIN:-}" ] || cargo build --release --quiet
    s=$(mktemp -d)
    trap 'rm -rf "$s"' EXIT
    m=tests/data/meshes/trunk_tapered.stl
    for ext in obj ply off stl glb; do
        "$bin" deform "$m" --target Source --out "$s/trunk.$ext" 2>/dev/null
    done
    "$bin" skeleton "$m" --out "$s/skeleton.glb" --sections 20 2>/dev/null
    "$bin" render-mesh "$m" --out "$s/trunk.exr" --width 24 --height 16 --samples 1
    "$bin" render-mesh "$m" --out "$s/trunk.png" --width 24 --height 16 --samples 1
    cat > "$s/tiny.ron" <<'RON'
Scene(mesh: Cuboid(around: 8, rings: 12), frames: 2, target: Line(), image: (width: 16, height: 16, samples: 1))
RON
    "$bin" render "$s/tiny.ron" --out "$s/tiny" --quiet
    printf '{"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],"buffers":[{"uri":"a.bin","byteLength":44}],"bufferViews":[{"buffer":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":6}],"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}]}' > "$s/uri.gltf"
    printf '0 0 0\n1 0 0\n2 1 0 # c\n3,1,1\n' > "$s/curve.txt"
    seed mesh_obj tests/data/bad/*.obj "$s/trunk.obj" tests/data/meshes/snake_coiled.obj
    seed mesh_ply tests/data/bad/*.ply "$s/trunk.ply"
    seed mesh_stl tests/data/bad/*.stl "$s/trunk.stl" tests/data/meshes/tentacle_notched.stl
    seed mesh_off tests/data/bad/*.off "$s/trunk.off"
    seed mesh_gltf tests/data/bad/*.gltf "$s/uri.gltf"
    seed mesh_glb tests/data/bad/*.glb "$s/trunk.glb" "$s/skeleton.glb"
    seed scene scenes/*.ron tests/data/scenes/*.ron "$s/tiny.ron"
    seed target "$s/curve.txt"
    for t in 'Line()' 'Arc(radius: 4.0)' 'Helix(radius: 2.0, pitch: -3.0)' 'Sine(amplitude: 1.0, wavelength: 6.0)' \
             'Spline(points: [(0,0,0), (1,2,0), (3,1,1)])' 'Polyline(file: "sub/b.bin")' 'Source' \
             'Geodesic(from: Source, to: Helix(radius: 3.0, pitch: 4.0), t: 0.5, method: Bishop)'; do
        printf '%s' "$t" > "$corpus/target/seed-$(printf '%s' "$t" | cksum | cut -d' ' -f1)"
    done
    seed polyline "$s/curve.txt"
    seed check_pc2 "$s/tiny/tiny.pc2"
    seed check_exr "$s/trunk.exr" "$s"/tiny/frames/*.exr
    seed check_png "$s/trunk.png" "$s"/tiny/frames/*.png
    seed check_glb "$s"/tiny/mesh/*.glb "$s/trunk.glb"
    "$bin" rig tests/data/scenes/check_golden.ron --out "$s/rig.bin" --quiet
    "$bin" render tests/data/scenes/farm.ron --out "$s/farm" --shard 1/3 --no-images --quiet
    mkdir -p "$corpus/rig_cache" && cp "$s/rig.bin" "$corpus/rig_cache/seed-rig.bin"
    seed shard_record "$s"/farm/shards/*.json
fi

summary=fuzz/summary.txt
: > "$summary"
for t in "${targets[@]}"; do
    mkdir -p "$corpus/$t" "fuzz/artifacts/$t"
    log=$(mktemp)
    echo "fuzzing $t for $secs s" >&2
    status=0
    # One worker (-fork=1) that keeps going past a crash, so each target
    # gets its whole time and every distinct crash is kept.
    (nice cargo +nightly fuzz run --debug-assertions "$t" "$corpus/$t" -- \
        -max_total_time="$secs" -rss_limit_mb=2048 -timeout=10 -max_len=65536 \
        -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1) >"$log" 2>&1 || status=$?
    runs=$(grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#')
    [ -n "$runs" ] || runs="?"
    crashes=$(find "fuzz/artifacts/$t" -type f | wc -l)
    printf '%-10s %8s s  %12s runs  %3s artifacts  exit %s\n' "$t" "$secs" "$runs" "$crashes" "$status" | tee -a "$summary"
    if [ "$status" -ne 0 ]; then
        grep -E 'panicked|ERROR|SUMMARY|Test unit written' "$log" | head -5 >&2 || true
    fi
    rm -f "$log"
done
echo "summary in $summary" >&2
