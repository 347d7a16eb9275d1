"""Check a render folder's USD stage with Pixar's own library (usd-core from
PyPI, installed into .venv by tools/setup_blender.sh).

    .venv/bin/python tools/usd_check.py RENDER_DIR

The stage opens; it has metersPerUnit 1, upAxis Y, timeCodesPerSecond equal
to the report's fps, start/end time codes equal to the first and last frame;
one Mesh whose topology equals the frame GLBs' triangles; at every frame one
time sample of points equal to that frame's GLB positions (within 1e-5 of
the bounding-box diagonal), an extent that bounds them, and unit normals.
Exits 1 on the first failure.
"""

import json
import pathlib
import struct
import sys

import numpy as np
from pxr import Usd, UsdGeom


def glb_mesh(path):
    """POSITION and indices of the first primitive... of every primitive, concatenated per node mesh."""
    data = path.read_bytes()
    magic, _version, _length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF", path
    json_len, _ = struct.unpack_from("<II", data, 12)
    doc = json.loads(data[20 : 20 + json_len])
    off = 20 + json_len
    bin_len, _ = struct.unpack_from("<II", data, off)
    blob = data[off + 8 : off + 8 + bin_len]

    def accessor(i):
        a = doc["accessors"][i]
        v = doc["bufferViews"][a["bufferView"]]
        comps = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[a["type"]]
        dtype = {5126: np.float32, 5125: np.uint32, 5123: np.uint16, 5121: np.uint8}[a["componentType"]]
        start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        count = a["count"] * comps
        arr = np.frombuffer(blob, dtype=dtype, count=count, offset=start)
        return arr.reshape(a["count"], comps) if comps > 1 else arr

    prims = doc["meshes"][0]["primitives"]
    positions = accessor(prims[0]["attributes"]["POSITION"]).astype(np.float64)
    indices = np.concatenate([accessor(p["indices"]).astype(np.int64) for p in prims])
    return positions, indices


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = pathlib.Path(sys.argv[1])
    report = json.loads((out / "report.json").read_text())
    name = report.get("scene") or report.get("name")
    stages = sorted(out.glob("*.usda")) + sorted(out.glob("*.usdc"))
    if not stages:
        print(f"FAIL: no USD stage in {out}")
        return 1
    path = stages[0]
    stage = Usd.Stage.Open(str(path))
    if stage is None:
        print(f"FAIL: {path}: pxr cannot open it")
        return 1
    problems = []
    if UsdGeom.GetStageMetersPerUnit(stage) != 1.0:
        problems.append(f"metersPerUnit {UsdGeom.GetStageMetersPerUnit(stage)}")
    if UsdGeom.GetStageUpAxis(stage) != UsdGeom.Tokens.y:
        problems.append(f"upAxis {UsdGeom.GetStageUpAxis(stage)}")
    meshes = [UsdGeom.Mesh(p) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    if len(meshes) != 1:
        print(f"FAIL: {path}: {len(meshes)} meshes")
        return 1
    mesh = meshes[0]
    frames = sorted(out.glob("mesh/*.glb"))
    if not frames:
        print(f"FAIL: {out}: no frame GLBs to compare with")
        return 1
    numbers = [int(f.name.split(".")[-2]) for f in frames]
    if stage.GetStartTimeCode() != numbers[0] or stage.GetEndTimeCode() != numbers[-1]:
        problems.append(f"time codes {stage.GetStartTimeCode()}..{stage.GetEndTimeCode()}, frames {numbers[0]}..{numbers[-1]}")
    fps = report.get("fps")
    if fps is not None and abs(stage.GetTimeCodesPerSecond() - fps) > 1e-9:
        problems.append(f"timeCodesPerSecond {stage.GetTimeCodesPerSecond()} vs fps {fps}")
    samples = mesh.GetPointsAttr().GetTimeSamples()
    if [int(s) for s in samples] != numbers:
        problems.append(f"{len(samples)} time samples for {len(numbers)} frames")
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
    worst = 0.0
    for k, f in zip(numbers, frames):
        pos, tri = glb_mesh(f)
        if k == numbers[0]:
            if not (np.all(counts == 3) and np.array_equal(indices, tri)):
                problems.append("faceVertexIndices differ from the frame GLB's triangles")
        pts = np.asarray(mesh.GetPointsAttr().Get(Usd.TimeCode(k)), dtype=np.float64)
        diag = np.linalg.norm(pos.max(0) - pos.min(0))
        if pts.shape != pos.shape:
            problems.append(f"frame {k}: {pts.shape} points, GLB {pos.shape}")
            break
        err = np.max(np.abs(pts - pos)) / diag
        worst = max(worst, err)
        if err > 1e-5:
            problems.append(f"frame {k}: points off the GLB by {err:.2e} of the diagonal")
        ext = np.asarray(mesh.GetExtentAttr().Get(Usd.TimeCode(k)))
        if np.any(pts.min(0) < ext[0] - 1e-6 * diag) or np.any(pts.max(0) > ext[1] + 1e-6 * diag):
            problems.append(f"frame {k}: extent does not bound the points")
        normals = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("normals")
        nv = np.asarray(normals.Get(Usd.TimeCode(k)), dtype=np.float64)
        if normals.GetInterpolation() != UsdGeom.Tokens.vertex or len(nv) != len(pts):
            problems.append(f"frame {k}: normals are not one per vertex")
        elif np.max(np.abs(np.linalg.norm(nv, axis=1) - 1.0)) > 1e-4:
            problems.append(f"frame {k}: normals are not unit length")
    if problems:
        print(f"FAIL: {path}: " + "; ".join(problems[:5]))
        return 1
    print(f"ok: {path}: {len(numbers)} time samples equal the frame GLBs (worst {worst:.1e} of the diagonal), {len(pts)} points, {len(counts)} faces")
    return 0


if __name__ == "__main__":
    sys.exit(main())
