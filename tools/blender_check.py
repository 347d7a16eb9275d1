#!/usr/bin/env python3
"""Check a `tubemorph render` folder in Blender, frame by frame.

    tools/setup_blender.sh                       # once: bpy 4.5.4 into .venv/
    .venv/bin/python tools/blender_check.py out/demo [--tol 1e-5] [--skip-frame-glbs]
    .venv/bin/python tools/blender_check.py --textured OUT.glb [--against IN.glb]

Imports, with Blender's own importers, and evaluates every frame through the
depsgraph (modifiers and shape keys applied):

  pc2    <scene>_rest.glb + a Mesh Cache modifier reading <scene>.pc2
  morph  <scene>.glb: one shape key per frame and a STEP weights animation
  glb    every per-frame file mesh/<scene>.NNNN.glb, imported one at a time
  usd    <scene>.usda (when the scene writes one): Blender's USD importer,
         played back with the stage's time codes (frame k is Blender frame k)

and compares the evaluated vertex positions with tubemorph's own positions:
the frame files read directly (a small GLB reader below, not Blender), with
glTF's Y-up turned into Blender's Z-up, (x, y, z) -> (x, -z, y). Before that
it checks that each frame file's positions hash to the checksum in
report.json. Prints the largest deviation per frame, relative to the frame's
bounding-box diagonal, and exits 1 if any exceeds --tol.

Frame numbering: tubemorph's frame k (from 1) is Blender frame k - 1: the
glTF importer maps time (k - 1) / fps to frame k - 1, and the PC2 cache
starts at frame 0 (Mesh Cache's default frame_start).

With --textured, checks one deformed textured GLB instead (what `tubemorph
deform` writes for a textured input): Blender imports it as one mesh with its
positions, a UV layer whose per-corner coordinates are the file's TEXCOORD_0
(Blender flips v: 1 - v), vertex colours when the file has COLOR_0, and the
file's material with an image texture that has pixels. With --against, the
output's TEXCOORD_0 must also be byte for byte the input's.
"""

import argparse
import json
import os
import struct
import sys
import time

import numpy as np

try:
    import bpy
except ImportError:
    sys.exit("blender_check.py: no bpy module; run tools/setup_blender.sh and use .venv/bin/python")


def read_glb(path):
    """The JSON document and the binary chunk of a GLB."""
    with open(path, "rb") as f:
        data = f.read()
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF" or version != 2:
        raise ValueError(f"{path}: not a glTF 2 binary")
    offset, doc, binary = 12, None, None
    while offset < length:
        chunk_len, chunk_type = struct.unpack_from("<II", data, offset)
        body = data[offset + 8 : offset + 8 + chunk_len]
        if chunk_type == 0x4E4F534A:
            doc = json.loads(body)
        elif chunk_type == 0x004E4942:
            binary = body
        offset += 8 + chunk_len
    return doc, binary


def read_glb_attribute(path, name):
    """Attribute `name` of the first primitive of the first mesh, as raw
    element bytes (strides removed), with its accessor; None if absent."""
    doc, binary = read_glb(path)
    index = doc["meshes"][0]["primitives"][0]["attributes"].get(name)
    if index is None:
        return None, None
    accessor = doc["accessors"][index]
    view = doc["bufferViews"][accessor["bufferView"]]
    size = {5126: 4, 5121: 1, 5123: 2}[accessor["componentType"]]
    dims = {"VEC2": 2, "VEC3": 3, "VEC4": 4}[accessor["type"]]
    element = size * dims
    stride = view.get("byteStride", element)
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    raw = b"".join(
        binary[start + i * stride : start + i * stride + element] for i in range(accessor["count"])
    )
    return raw, accessor


def decode(raw, accessor):
    """Element bytes as float64 (N, dims), normalized integers scaled to [0, 1]."""
    ct = accessor["componentType"]
    dims = {"VEC2": 2, "VEC3": 3, "VEC4": 4}[accessor["type"]]
    dtype, scale = {5126: ("<f4", 1.0), 5121: ("u1", 255.0), 5123: ("<u2", 65535.0)}[ct]
    return (np.frombuffer(raw, dtype=dtype).astype(np.float64) / scale).reshape(-1, dims)


def read_glb_positions(path):
    """POSITION of the first primitive of the first mesh, as float32 (V, 3)."""
    doc, binary = read_glb(path)
    accessor = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]
    view = doc["bufferViews"][accessor["bufferView"]]
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    count = accessor["count"]
    assert accessor["componentType"] == 5126 and accessor["type"] == "VEC3"
    assert view.get("byteStride", 12) == 12
    return np.frombuffer(binary, dtype="<f4", count=3 * count, offset=start).reshape(count, 3)


def fnv1a64(data):
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def to_blender(p):
    """glTF Y-up -> Blender Z-up: (x, y, z) -> (x, -z, y)."""
    return np.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1).astype(np.float64)


def evaluated_positions(obj):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(depsgraph)
    mesh = ev.to_mesh()
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
    mesh.vertices.foreach_get("co", co)
    ev.to_mesh_clear()
    co = co.reshape(-1, 3)
    m = np.array(obj.matrix_world)
    if not np.allclose(m, np.eye(4)):
        co = co @ m[:3, :3].T + m[:3, 3]
    return co


def import_glb(path):
    before = set(bpy.data.objects)
    bpy.ops.import_scene.gltf(filepath=os.path.abspath(path))
    new = [o for o in bpy.data.objects if o not in before and o.type == "MESH"]
    if len(new) != 1:
        raise RuntimeError(f"{path}: expected one mesh object, the importer made {len(new)}")
    return new[0]


def remove(obj):
    mesh = obj.data
    bpy.data.objects.remove(obj, do_unlink=True)
    if mesh is not None and mesh.users == 0:
        bpy.data.meshes.remove(mesh)


def deviation(actual, expected):
    if actual.shape != expected.shape:
        return float("inf"), f"{len(actual)} vertices, expected {len(expected)}"
    diag = float(np.linalg.norm(expected.max(axis=0) - expected.min(axis=0))) or 1.0
    return float(np.abs(actual - expected).max()) / diag, ""


def check_textured(path, against, tol):
    """Import a textured GLB and check that its UVs, colours and material survive."""
    t = time.time()
    doc, _ = read_glb(path)
    uv_raw, uv_acc = read_glb_attribute(path, "TEXCOORD_0")
    if uv_raw is None:
        sys.exit(f"{path}: no TEXCOORD_0 to check")
    if against:
        want, _ = read_glb_attribute(against, "TEXCOORD_0")
        if want != uv_raw:
            sys.exit(f"{path}: TEXCOORD_0 differs from {against}'s")
        print(f"TEXCOORD_0 byte for byte the input's ({len(uv_raw)} bytes)")
    uv = decode(uv_raw, uv_acc)
    color_raw, color_acc = read_glb_attribute(path, "COLOR_0")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    obj = import_glb(path)
    mesh = obj.data
    positions = to_blender(read_glb_positions(path))
    dev, why = deviation(evaluated_positions(obj), positions)
    if dev > tol:
        sys.exit(f"{path}: positions deviate by {dev:.3e} ({why})")
    if len(mesh.uv_layers) == 0:
        sys.exit(f"{path}: Blender imported no UV layer")
    loops = len(mesh.loops)
    vertex_of_loop = np.empty(loops, dtype=np.int64)
    mesh.loops.foreach_get("vertex_index", vertex_of_loop)
    got = np.empty(loops * 2, dtype=np.float64)
    mesh.uv_layers[0].data.foreach_get("uv", got)
    got = got.reshape(-1, 2)
    want = uv[vertex_of_loop]
    want = np.stack([want[:, 0], 1.0 - want[:, 1]], axis=1)
    uv_dev = float(np.abs(got - want).max())
    if uv_dev > 1e-6:
        sys.exit(f"{path}: UV layer deviates from TEXCOORD_0 by {uv_dev:.3e}")
    print(f"UV layer `{mesh.uv_layers[0].name}`: {loops} corners match TEXCOORD_0 (max {uv_dev:.1e})")
    if color_raw is not None:
        if len(mesh.color_attributes) == 0:
            sys.exit(f"{path}: Blender imported no colour attribute for COLOR_0")
        print(f"colour attribute `{mesh.color_attributes[0].name}` imported")
    names = [m["name"] for m in doc.get("materials", []) if "name" in m]
    mats = [m for m in mesh.materials if m is not None]
    if not mats:
        sys.exit(f"{path}: Blender imported no material")
    for name in names:
        if not any(m.name == name or m.name.startswith(name + ".") for m in mats):
            sys.exit(f"{path}: material `{name}` is missing (Blender has {[m.name for m in mats]})")
    images = [
        n.image
        for m in mats
        if m.use_nodes
        for n in m.node_tree.nodes
        if n.type == "TEX_IMAGE" and n.image is not None
    ]
    if doc.get("images") and not images:
        sys.exit(f"{path}: the material has no image texture")
    for img in images:
        w, h = img.size
        if w * h == 0 or not img.has_data:
            sys.exit(f"{path}: image `{img.name}` has no pixels")
    print(
        f"ok: {path}: material {[m.name for m in mats]}, "
        f"{len(images)} image texture(s) {[tuple(i.size) for i in images]}, "
        f"positions within {dev:.1e} ({time.time() - t:.1f} s)"
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", nargs="?", help="a folder written by tubemorph render (full render)")
    ap.add_argument("--tol", type=float, default=1e-5, help="largest deviation / bbox diagonal (default 1e-5)")
    ap.add_argument("--skip-frame-glbs", action="store_true", help="do not import every mesh/*.glb (the slowest part)")
    ap.add_argument("--textured", metavar="GLB", help="check one textured GLB instead of a render folder")
    ap.add_argument("--against", metavar="GLB", help="with --textured: the input whose TEXCOORD_0 it must keep")
    args = ap.parse_args()
    if args.textured:
        check_textured(args.textured, args.against, args.tol)
        return
    if not args.dir:
        ap.error("give a render folder or --textured GLB")

    t_all = time.time()
    with open(os.path.join(args.dir, "report.json")) as f:
        report = json.load(f)
    name, fps = report["scene"], report["fps"]
    if not report.get("full_render"):
        sys.exit(f"{args.dir}: report.json is not from a full render")
    records = {r["frame"]: r for r in report["frames"] if not r["refused"]}
    frames = sorted(records)
    print(f"blender {bpy.app.version_string}: checking {args.dir} ({name}, {len(frames)} frames at {fps} fps)")

    # tubemorph's own positions, with their report checksums.
    expected = {}
    for k in frames:
        p = read_glb_positions(os.path.join(args.dir, "mesh", f"{name}.{k:04d}.glb"))
        want = records[k]["checksum"]
        got = f"fnv1a64:{fnv1a64(p.astype('<f4').tobytes()):016x}"
        if got != want:
            sys.exit(f"frame {k}: mesh/{name}.{k:04d}.glb hashes to {got}, report.json says {want}")
        expected[k] = to_blender(p)
    print(f"frame files match report.json checksums ({time.time() - t_all:.1f} s)")

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = max(1, round(fps))
    scene.render.fps_base = scene.render.fps / fps

    results = {k: {} for k in frames}
    timings = {}

    # 1. Rest mesh + PC2 through the Mesh Cache modifier.
    t = time.time()
    has_pc2 = os.path.exists(os.path.join(args.dir, f"{name}.pc2"))
    rest = None if not has_pc2 else import_glb(os.path.join(args.dir, f"{name}_rest.glb"))
    if rest is not None:
        mod = rest.modifiers.new("tubemorph_pc2", "MESH_CACHE")
        mod.cache_format = "PC2"
        mod.filepath = os.path.abspath(os.path.join(args.dir, f"{name}.pc2"))
        for k in frames:
            scene.frame_set(k - 1)
            results[k]["pc2"] = deviation(evaluated_positions(rest), expected[k])
        remove(rest)
        timings["pc2"] = time.time() - t

    # 2. The morph-target sequence: shape keys + STEP animation.
    t = time.time()
    if os.path.exists(os.path.join(args.dir, f"{name}.glb")):
        seq = import_glb(os.path.join(args.dir, f"{name}.glb"))
        keys = seq.data.shape_keys
        n_keys = len(keys.key_blocks) - 1 if keys else 0
        if n_keys != report["frame_count"]:
            sys.exit(f"{name}.glb: {n_keys} shape keys, the scene has {report['frame_count']} frames")
        for k in frames:
            scene.frame_set(k - 1)
            results[k]["morph"] = deviation(evaluated_positions(seq), expected[k])
        remove(seq)
        timings["morph"] = time.time() - t

    # 4 (before 3, whose imports change the scene). The USD stage through
    # Blender's own USD importer: Y-up turned to Z-up and metersPerUnit
    # applied by the importer, points read per frame by its cache modifier.
    usd_path = os.path.join(args.dir, f"{name}.usda")
    if os.path.exists(usd_path):
        t = time.time()
        before = set(bpy.data.objects)
        bpy.ops.wm.usd_import(filepath=os.path.abspath(usd_path))
        new = [o for o in bpy.data.objects if o not in before and o.type == "MESH"]
        if len(new) != 1:
            sys.exit(f"{usd_path}: expected one mesh object, Blender's USD importer made {len(new)}")
        for k in frames:
            scene.frame_set(k)
            results[k]["usd"] = deviation(evaluated_positions(new[0]), expected[k])
        for o in [o for o in bpy.data.objects if o not in before]:
            bpy.data.objects.remove(o, do_unlink=True)
        timings["usd"] = time.time() - t

    # 3. Every per-frame GLB.
    if not args.skip_frame_glbs:
        t = time.time()
        for k in frames:
            obj = import_glb(os.path.join(args.dir, "mesh", f"{name}.{k:04d}.glb"))
            results[k]["glb"] = deviation(evaluated_positions(obj), expected[k])
            remove(obj)
        timings["glb"] = time.time() - t

    kinds = [c for c in ("pc2", "morph", "usd", "glb") if c in results[frames[0]]]
    print(f"{'frame':>6}  " + "  ".join(f"{c + ' dev':>11}" for c in kinds) + "  status")
    failed = []
    worst = {c: 0.0 for c in kinds}
    for k in frames:
        row, bad = [], []
        for c in kinds:
            dev, why = results[k][c]
            worst[c] = max(worst[c], dev)
            row.append(f"{dev:11.3e}")
            if dev > args.tol:
                bad.append(f"{c} {why or f'{dev:.3e} > {args.tol:g}'}")
        if bad:
            failed.append(k)
        print(f"{k:>6}  " + "  ".join(row) + ("  ok" if not bad else "  FAIL: " + "; ".join(bad)))
    print(
        "worst: "
        + ", ".join(f"{c} {worst[c]:.3e}" for c in kinds)
        + " (of the bounding-box diagonal); "
        + ", ".join(f"{c} {timings[c]:.1f} s" for c in kinds)
        + f"; total {time.time() - t_all:.1f} s"
    )
    if failed:
        print(f"blender_check: {len(failed)} frames deviate by more than {args.tol:g}: {failed}", file=sys.stderr)
        sys.exit(1)
    print(f"ok: {len(frames)} frames match within {args.tol:g} of the bounding-box diagonal")


if __name__ == "__main__":
    main()
