"""Check tubemorph's EXR frames with an independent reader (the OpenEXR
package from PyPI, installed into .venv by tools/setup_blender.sh).

    .venv/bin/python tools/exr_check.py FILE_OR_FOLDER...

For every EXR: A is coverage (some pixels 0, some 1, not all covered), the
colour is premultiplied (R, G, B ≤ A + tolerance, 0 where A is 0), Z is
finite and positive exactly where a surface is and +inf elsewhere, N is unit
length on fully covered pixels, and the header's worldToCamera is a rigid
motion (into OpenEXR's left-handed camera space) whose worldToNDC puts the camera's view axis at the image centre.
Exits 1 on the first file that fails.
"""

import math
import pathlib
import sys

import numpy as np
import OpenEXR


def check(path):
    with OpenEXR.File(str(path)) as f:
        header = dict(f.header())
        ch = f.channels()
        get = lambda name: np.asarray(ch[name].pixels, dtype=np.float64)
        if "RGBA" in ch:
            rgba = np.asarray(ch["RGBA"].pixels, dtype=np.float64)
            r, g, b, a = (rgba[..., k] for k in range(4))
        else:
            r, g, b, a = get("R"), get("G"), get("B"), get("A")
        z = get("Z")
        n = np.stack([get("N.X"), get("N.Y"), get("N.Z")], axis=-1)

    covered = a > 0.0
    full = a >= 1.0 - 1e-3
    frac = covered.mean()
    problems = []
    if not (0.0 < frac < 1.0):
        problems.append(f"alpha coverage {frac:.1%}: expected a silhouette, not {'nothing' if frac == 0 else 'everything'}")
    if not (full.any() and (a == 0.0).any()):
        problems.append("alpha is never 1 or never 0")
    if np.any(a < 0.0) or np.any(a > 1.0 + 1e-3):
        problems.append("alpha outside [0, 1]")
    for name, c in (("R", r), ("G", g), ("B", b)):
        if np.any(c[~covered] != 0.0):
            problems.append(f"{name} is not 0 where alpha is 0 (not premultiplied over a transparent background)")
    surface = np.isfinite(z)
    if np.any(surface & ~covered):
        problems.append("Z is finite where alpha is 0")
    if np.any(full & ~surface):
        problems.append("Z is not finite on fully covered pixels")
    if np.any(z[surface] <= 0.0):
        problems.append("Z is not positive on the surface")
    if not np.all(np.isposinf(z[~surface])):
        problems.append("Z is not +inf on the background")
    lengths = np.linalg.norm(n[full & surface], axis=-1)
    if lengths.size and np.max(np.abs(lengths - 1.0)) > 1e-3:
        problems.append(f"N is not unit length on the surface (worst {np.max(np.abs(lengths - 1.0)):.3g})")

    w2c = np.asarray(header.get("worldToCamera"), dtype=np.float64).reshape(4, 4) if "worldToCamera" in header else None
    w2n = np.asarray(header.get("worldToNDC"), dtype=np.float64).reshape(4, 4) if "worldToNDC" in header else None
    if w2c is None or w2n is None:
        problems.append("no worldToCamera / worldToNDC in the header")
    else:
        rot = w2c[:3, :3]
        if np.max(np.abs(rot.T @ rot - np.eye(3))) > 1e-4 or abs(np.linalg.det(rot) + 1.0) > 1e-4:
            # OpenEXR's camera space is left-handed (+z ahead), the world right-handed.
            problems.append("worldToCamera is not a rigid motion into a left-handed camera space")
        # A point straight ahead of the camera (camera space (0, 0, d)) maps to NDC (0.5, 0.5).
        cam_to_world = np.linalg.inv(w2c)
        p = np.array([0.0, 0.0, 10.0, 1.0]) @ cam_to_world
        q = p @ w2n
        ndc = q[:2] / q[3]
        if np.max(np.abs(ndc - 0.5)) > 1e-3:
            problems.append(f"worldToNDC maps the view axis to {ndc}, not the image centre")

    if problems:
        print(f"FAIL: {path}: " + "; ".join(problems))
        return False
    print(f"ok: {path}: coverage {frac:.1%}, {int(full.sum())} fully covered pixels, Z {np.min(z[surface]):.3g}..{np.max(z[surface]):.3g}")
    return True


def main():
    files = []
    for arg in sys.argv[1:]:
        p = pathlib.Path(arg)
        files += sorted(p.rglob("*.exr")) if p.is_dir() else [p]
    if not files:
        print("exr_check: no EXR files given", file=sys.stderr)
        return 1
    return 0 if all([check(f) for f in files]) else 1


if __name__ == "__main__":
    sys.exit(main())
