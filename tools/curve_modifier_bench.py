"""Per-frame cost of Blender's Curve modifier beside `tubemorph deform`, on
the same straight tube bent onto the same helix, in one run.

    .venv/bin/python tools/curve_modifier_bench.py [--around 250 --rings 400]
        [--radius 3 --pitch 4] [--frames 30] [--tubemorph target/release/tubemorph]

Writes a straight open tube (`around` × `rings` vertices, radius 0.5,
length 40 along +X) as OBJ into a temporary folder, then

- Blender (bpy from PyPI, installed by tools/setup_blender.sh): the tube
  with a Curve modifier on a helix polyline of the same length (deform axis
  +X); each frame nudges the curve object so the depsgraph evaluates the
  modifier again, and times `depsgraph.update()` plus reading the evaluated
  mesh's vertex count (the modifier's work; Blender maps every vertex onto
  the curve, it solves nothing);
- tubemorph: `deform MESH --target 'Helix(radius: R, pitch: P)' --report`,
  three runs, `timings_ms.frame` (the target sampled, the RCC checked, every
  vertex placed; the rig is built once before and not counted).

Prints one line per side and the ratio. Times are wall clock on this
machine, medians.
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time


def write_tube(path, around, rings, radius=0.5, length=40.0):
    with open(path, "w") as f:
        for i in range(rings):
            x = length * i / (rings - 1)
            for j in range(around):
                a = 2.0 * math.pi * j / around
                f.write(f"v {x:.6f} {radius * math.cos(a):.6f} {radius * math.sin(a):.6f}\n")
        for i in range(rings - 1):
            for j in range(around):
                a = i * around + j + 1
                b = i * around + (j + 1) % around + 1
                c, d = a + around, b + around
                f.write(f"f {a} {b} {d}\nf {a} {d} {c}\n")


def blender_ms(obj_path, radius, pitch, length, frames):
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.obj_import(filepath=obj_path, forward_axis="Y", up_axis="Z")
    tube = bpy.context.selected_objects[0]
    # A helix of the tube's length: arc length per turn sqrt((2πR)² + P²).
    turn = math.hypot(2.0 * math.pi * radius, pitch)
    turns = length / turn
    n = 2000
    curve = bpy.data.curves.new("helix", "CURVE")
    curve.dimensions = "3D"
    spline = curve.splines.new("POLY")
    spline.points.add(n - 1)
    for k in range(n):
        t = 2.0 * math.pi * turns * k / (n - 1)
        spline.points[k].co = (pitch * t / (2.0 * math.pi), radius * math.cos(t), radius * math.sin(t), 1.0)
    helix = bpy.data.objects.new("helix", curve)
    bpy.context.scene.collection.objects.link(helix)
    mod = tube.modifiers.new("Curve", "CURVE")
    mod.object = helix
    mod.deform_axis = "POS_X"
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    times = []
    for k in range(frames + 1):
        helix.location.x = 1e-4 * (k % 2)
        t = time.perf_counter()
        depsgraph.update()
        count = len(tube.evaluated_get(depsgraph).data.vertices)
        elapsed = (time.perf_counter() - t) * 1e3
        if k > 0:  # the first evaluation warms caches
            times.append(elapsed)
    assert count == len(tube.data.vertices)
    return statistics.median(times), count


def tubemorph_ms(binary, obj_path, radius, pitch, folder):
    runs = []
    for k in range(3):
        report = os.path.join(folder, f"r{k}.json")
        out = os.path.join(folder, f"bent{k}.glb")
        subprocess.run(
            [binary, "deform", obj_path, "--target", f"Helix(radius: {radius}, pitch: {pitch})",
             "--out", out, "--report", report],
            check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
        with open(report) as f:
            r = json.load(f)
        runs.append((r["timings_ms"]["frame"], r["timings_ms"]["rig"], r["vertices"]))
    frame = statistics.median(x[0] for x in runs)
    rig = statistics.median(x[1] for x in runs)
    return frame, rig, runs[0][2]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--around", type=int, default=250)
    p.add_argument("--rings", type=int, default=400)
    p.add_argument("--radius", type=float, default=3.0)
    p.add_argument("--pitch", type=float, default=4.0)
    p.add_argument("--frames", type=int, default=30)
    p.add_argument("--tubemorph", default="target/release/tubemorph")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        obj = os.path.join(folder, "tube.obj")
        write_tube(obj, a.around, a.rings)
        tm_frame, tm_rig, tm_vertices = tubemorph_ms(a.tubemorph, obj, a.radius, a.pitch, folder)
        bl_frame, bl_vertices = blender_ms(obj, a.radius, a.pitch, 40.0, a.frames)
    print(f"tube: {tm_vertices} vertices ({a.around} around x {a.rings} rings), helix radius {a.radius} pitch {a.pitch}")
    print(f"blender {__import__('bpy').app.version_string} Curve modifier: {bl_frame:.2f} ms per frame (median of {a.frames}, {bl_vertices} vertices)")
    print(f"tubemorph deform: {tm_frame:.2f} ms per frame (timings_ms.frame, median of 3; rig {tm_rig:.0f} ms once)")
    print(f"ratio tubemorph / Blender: {tm_frame / bl_frame:.2f}")


if __name__ == "__main__":
    sys.exit(main())
