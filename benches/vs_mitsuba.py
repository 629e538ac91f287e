#!/usr/bin/env python3
"""tracer against Mitsuba 3, in one run, on the same machine: `python3 benches/vs_mitsuba.py`.

For each benchmark scene this script
  1. renders it with `tracer --stage render` (the release binary, built first if missing) and
     reads the trace's Mrays/s from `render.json` (best of `--repeat` runs);
  2. renders the same scene with Mitsuba 3 (variant `llvm_ad_rgb`, the `aov` integrator with a
     single `depth` AOV, one sample at each pixel centre, a box filter), timing the `mi.render` call only,
     best of `--repeat` calls after one warm-up call that compiles the kernel;
  3. prints one table: both speeds and their ratio.

It also times the whole `tracer` process (start to exit, all three files written) against
Mitsuba's render call alone.

Scenes: the embedded default scene (3 spheres, 2 boxes), the constant-density and opaque
blocks of `constant_density` and `opaque` below, 1000 ellipsoids and oriented boxes
(`transformed`; Mitsuba's `ellipsoids` takes each one's scale and rotation, its mesh the
boxes' transformed corners), and random sphere scenes made by
`random_spheres`, which is the generator of `benches/render.rs` (same xorshift, same
seed, same ranges), so `cargo bench` and this script measure the same geometry.

Mitsuba is not a dependency of tracer: `pip install mitsuba` first. Without it the script says
so and exits 0 (skipped). Machines vary by about ±20 % between runs; compare ratios from one run.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

try:
    import tomllib
except ImportError:  # Python < 3.11
    tomllib = None

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MASK = (1 << 64) - 1


class Rng:
    """The xorshift generator of benches/render.rs."""

    def __init__(self, seed):
        self.s = seed

    def uniform(self, lo, hi):
        s = self.s
        s ^= (s << 13) & MASK
        s ^= s >> 7
        s ^= (s << 17) & MASK
        self.s = s
        return lo + (hi - lo) * ((s >> 11) / float(1 << 53))


def random_spheres(n, radius, size):
    """TOML text of n random spheres (seed 2026), as in benches/render.rs."""
    rng = Rng(2026)
    lines = [
        "[camera]",
        "eye = [0, 0, 12]",
        "coi = [0, 0, 0]",
        "fov_y = 50",
        f"resolution = [{size[0]}, {size[1]}]",
    ]
    for _ in range(n):
        c = [rng.uniform(-8.0, 8.0), rng.uniform(-5.0, 5.0), rng.uniform(-10.0, 2.0)]
        r = rng.uniform(radius[0], radius[1])
        col = [rng.uniform(0.1, 1.0) for _ in range(3)]
        lines += [
            "[[sphere]]",
            f"center = [{c[0]!r}, {c[1]!r}, {c[2]!r}]",
            f"radius = {r!r}",
            f"color = [{col[0]!r}, {col[1]!r}, {col[2]!r}]",
        ]
    return "\n".join(lines) + "\n"


def block_camera(side, size):
    """The camera lines of a block of side `side`, seen whole from in front."""
    return [
        "[camera]",
        f"eye = [{0.1 * side!r}, {0.35 * side!r}, {1.6 * side!r}]",
        "coi = [0, 0, 0]",
        "fov_y = 45",
        f"resolution = [{size[0]}, {size[1]}]",
    ]


def block(n, size, seed, spacing):
    """TOML text of n objects, spheres and boxes alternating, in a cube whose side is
    `spacing · n^(1/3)` (so one object per spacing³ whatever n), seen whole from in front."""
    rng = Rng(seed)
    side = spacing * n ** (1.0 / 3.0)
    lines = block_camera(side, size)
    for k in range(n):
        c = [rng.uniform(-side / 2, side / 2) for _ in range(3)]
        col = [rng.uniform(0.1, 1.0) for _ in range(3)]
        if k % 2 == 0:
            r = rng.uniform(0.3, 0.9)
            lines += ["[[sphere]]", f"center = [{c[0]!r}, {c[1]!r}, {c[2]!r}]", f"radius = {r!r}"]
        else:
            h = [rng.uniform(0.2, 0.8) for _ in range(3)]
            lines += [
                "[[box]]",
                f"min = [{c[0] - h[0]!r}, {c[1] - h[1]!r}, {c[2] - h[2]!r}]",
                f"max = [{c[0] + h[0]!r}, {c[1] + h[1]!r}, {c[2] + h[2]!r}]",
            ]
        lines.append(f"color = [{col[0]!r}, {col[1]!r}, {col[2]!r}]")
    return "\n".join(lines) + "\n"


def constant_density(n, size):
    """TOML text of n objects at one density whatever n (a block, seed 2027, one object
    per 4³), so that a ray meets about as many objects before its hit in every scene; sparse:
    about 4 % of the rays pass through the whole block at 100 000 objects."""
    return block(n, size, 2027, 4.0)


def opaque(n, size):
    """TOML text of n objects as in constant_density, but eight times as dense (seed
    2028, one object per 2³): nearly every ray stops within a few objects of the front, so
    that what lies behind should cost nothing."""
    return block(n, size, 2028, 2.0)


def transformed(n, size):
    """TOML text of n objects under transforms, ellipsoids and oriented boxes alternating
    (seed 2029): each the unit sphere or cube scaled by 0.2–1.0 per axis, rotated about a
    random axis by a random angle, and placed in a block of one object per 4³ seen whole
    from in front, as `constant_density`."""
    rng = Rng(2029)
    side = 4.0 * n ** (1.0 / 3.0)
    lines = block_camera(side, size)
    for k in range(n):
        c = [rng.uniform(-side / 2, side / 2) for _ in range(3)]
        s = [rng.uniform(0.2, 1.0) for _ in range(3)]
        axis = [rng.uniform(-1.0, 1.0) for _ in range(3)]
        if sum(x * x for x in axis) < 1e-6:
            axis = [0.0, 0.0, 1.0]
        angle = rng.uniform(-180.0, 180.0)
        col = [rng.uniform(0.1, 1.0) for _ in range(3)]
        if k % 2 == 0:
            lines += ["[[sphere]]", "center = [0, 0, 0]", "radius = 1"]
        else:
            lines += ["[[box]]", "min = [-1, -1, -1]", "max = [1, 1, 1]"]
        lines += [
            f"transform = {{ scale = [{s[0]!r}, {s[1]!r}, {s[2]!r}], "
            f"rotate = {{ axis = [{axis[0]!r}, {axis[1]!r}, {axis[2]!r}], angle = {angle!r} }}, "
            f"translate = [{c[0]!r}, {c[1]!r}, {c[2]!r}] }}",
            f"color = [{col[0]!r}, {col[1]!r}, {col[2]!r}]",
        ]
    return "\n".join(lines) + "\n"


def placement(obj):
    """An object's `transform` as (translation, unit axis, angle in radians, scale), or None."""
    t = obj.get("transform")
    if t is None:
        return None
    assert "matrix" not in t, "the benchmark's scenes give their transforms by steps"
    rot = t.get("rotate", {"axis": [0.0, 0.0, 1.0], "angle": 0.0})
    axis = [float(x) for x in rot["axis"]]
    norm = sum(x * x for x in axis) ** 0.5
    return (
        [float(x) for x in t.get("translate", [0, 0, 0])],
        [x / norm for x in axis],
        float(rot["angle"]) * 3.141592653589793 / 180.0,
        [float(x) for x in t.get("scale", [1, 1, 1])],
    )


def rotate(axis, angle, v):
    """v turned by `angle` about the unit `axis` (Rodrigues)."""
    import math

    c, s = math.cos(angle), math.sin(angle)
    d = sum(a * b for a, b in zip(axis, v))
    cross = [axis[1] * v[2] - axis[2] * v[1], axis[2] * v[0] - axis[0] * v[2], axis[0] * v[1] - axis[1] * v[0]]
    return [v[k] * c + cross[k] * s + axis[k] * d * (1 - c) for k in range(3)]


def load_scene(path):
    """The scene as a dict, with the tracer's defaults filled in."""
    with open(path, "rb") as f:
        s = tomllib.load(f)
    cam = {"eye": [0, 0, 5], "coi": [0, 0, 0], "up": [0, 1, 0], "fov_y": 60, "resolution": [640, 480]}
    cam.update(s.get("camera", {}))
    return cam, s.get("sphere", []), s.get("box", [])


def box_mesh(mi, boxes):
    """Every box as one triangle mesh: 8 vertices and 12 triangles a box."""
    positions, faces = [], []
    quads = [(0, 2, 6, 4), (1, 5, 7, 3), (0, 4, 5, 1), (2, 3, 7, 6), (0, 1, 3, 2), (4, 6, 7, 5)]
    for b in boxes:
        lo, hi = b["min"], b["max"]
        first = len(positions) // 3
        p = placement(b)
        for k in range(8):
            corner = [float(hi[a] if (k >> a) & 1 else lo[a]) for a in range(3)]
            if p is not None:
                t, axis, angle, s = p
                corner = rotate(axis, angle, [corner[a] * s[a] for a in range(3)])
                corner = [corner[a] + t[a] for a in range(3)]
            positions += corner
        for q in quads:
            faces += [first + q[0], first + q[1], first + q[2], first + q[0], first + q[2], first + q[3]]
    mesh = mi.Mesh("boxes", len(positions) // 3, len(faces) // 3)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(positions)
    params["faces"] = mi.UInt32(faces)
    params.update()
    return mesh


def mitsuba_scene(mi, path, size, grouped):
    """The tracer scene as a Mitsuba scene dictionary. `grouped` (Mitsuba at its
    strongest): every sphere in one `ellipsoids` shape (extent 1: the ellipsoid itself,
    not a Gaussian's support) and every box in one triangle mesh, so that the scene holds
    two shapes whatever its size; otherwise a `sphere` and a `cube` plugin per object,
    Mitsuba's slow path (a virtual call per shape)."""
    cam, spheres, boxes = load_scene(path)
    # Mitsuba's `sphere` plugin refuses a non-uniform scale: a scene of transformed
    # objects is always given grouped.
    grouped = grouped or any(placement(o) for o in spheres + boxes)
    T = mi.ScalarTransform4f
    d = {
        "type": "scene",
        "integrator": {"type": "aov", "aovs": "dd.y:depth"},
        "sensor": {
            "type": "perspective",
            "fov": float(cam["fov_y"]),
            "fov_axis": "y",
            "near_clip": 1e-6,
            "far_clip": 1e7,
            "to_world": T().look_at(origin=cam["eye"], target=cam["coi"], up=cam["up"]),
            "film": {
                "type": "hdrfilm",
                "width": size[0],
                "height": size[1],
                "rfilter": {"type": "box"},
                "pixel_format": "luminance",
            },
            # One sample at the pixel centre: a 1×1 stratified pattern without jitter.
            "sampler": {"type": "stratified", "sample_count": 1, "jitter": False},
        },
    }
    if grouped:
        if spheres:
            data = []
            for s in spheres:
                r = float(s["radius"])
                p = placement(s)
                if p is None:
                    # The quaternion is (x, y, z, w): the identity is (0, 0, 0, 1).
                    data += [float(x) for x in s["center"]] + [r, r, r, 0.0, 0.0, 0.0, 1.0]
                else:
                    import math

                    assert s["center"] == [0, 0, 0] and r == 1.0, "a transformed unit sphere"
                    t, axis, angle, sc = p
                    h = math.sin(angle / 2)
                    data += t + sc + [axis[0] * h, axis[1] * h, axis[2] * h, math.cos(angle / 2)]
            d["spheres"] = {
                "type": "ellipsoids",
                "extent": 1.0,
                "data": mi.TensorXf(data, shape=(len(spheres), 10)),
            }
        if boxes:
            d["boxes"] = box_mesh(mi, boxes)
        return mi.load_dict(d)
    for k, s in enumerate(spheres):
        d[f"sphere{k}"] = {"type": "sphere", "center": s["center"], "radius": float(s["radius"])}
    for k, b in enumerate(boxes):
        lo, hi = b["min"], b["max"]
        centre = [(a + c) / 2 for a, c in zip(lo, hi)]
        # A flat box (min = max on an axis) gets a tiny thickness: a cube cannot be scaled to 0.
        half = [max((c - a) / 2, 1e-9) for a, c in zip(lo, hi)]
        d[f"box{k}"] = {"type": "cube", "to_world": T().translate(centre).scale(half)}
    return mi.load_dict(d)


def time_mitsuba(mi, dr, scene, repeat):
    """Best seconds of the render call, after one warm-up call."""
    img = mi.render(scene, spp=1)
    dr.eval(img)
    dr.sync_thread()
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        img = mi.render(scene, spp=1)
        dr.eval(img)
        dr.sync_thread()
        best = min(best, time.perf_counter() - t)
    return best


def time_tracer(binary, scene, size, out, repeat, extra):
    """Best trace Mrays/s from render.json, best whole-process seconds, and the render.json."""
    best_mrays, best_wall, numbers = 0.0, float("inf"), None
    args = [binary, "--stage", "render", "--size", f"{size[0]}x{size[1]}", "--out", out] + extra
    if scene:
        args += ["--scene", scene]
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(args, check=True, stderr=subprocess.DEVNULL)
        wall = time.perf_counter() - t
        with open(os.path.join(out, "render.json")) as f:
            j = json.load(f)
        if j["mrays_per_second"] > best_mrays:
            best_mrays, numbers = j["mrays_per_second"], j
        best_wall = min(best_wall, wall)
    return best_mrays, best_wall, numbers


def cpu_name():
    """The CPU's model name and its widest SIMD, as /proc/cpuinfo says."""
    try:
        with open("/proc/cpuinfo") as f:
            text = f.read()
    except OSError:
        return "unknown"
    name = next((l.split(":", 1)[1].strip() for l in text.splitlines() if l.startswith("model name")), "?")
    flags = next((l.split(":", 1)[1].split() for l in text.splitlines() if l.startswith("flags")), [])
    isa = "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "SSE2"
    return f"{name}, {isa}"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--repeat", type=int, default=5, help="timed Mitsuba render calls (best is kept)")
    p.add_argument("--runs", type=int, default=10, help="timed tracer runs (best is kept)")
    p.add_argument("--binary", default=os.path.join(ROOT, "target", "release", "tracer"))
    p.add_argument("--quick", action="store_true", help="only the default scene")
    p.add_argument(
        "--per-shape",
        action="store_true",
        help="Mitsuba with a plugin per object (its slow path) instead of one ellipsoids shape and one mesh",
    )
    p.add_argument("tracer_args", nargs="*", help="extra tracer flags, e.g. -- --kernel scalar")
    a = p.parse_args()
    try:
        import drjit as dr
        import mitsuba as mi
    except ImportError:
        print("skipped: Mitsuba 3 is not installed (pip install mitsuba)")
        return 0
    if tomllib is None:
        print("skipped: needs Python ≥ 3.11 (tomllib)")
        return 0
    mi.set_variant("llvm_ad_rgb")
    if not os.path.exists(a.binary):
        subprocess.run(["cargo", "build", "--release"], cwd=ROOT, check=True)

    tmp = tempfile.mkdtemp(prefix="tracer-vs-mitsuba-")
    try:
        scenes = [("default scene (3 spheres, 2 boxes)", os.path.join(ROOT, "scenes", "default.toml"), [1920, 1080])]
        if not a.quick:
            for n, radius in [(100, (0.2, 0.8)), (10_000, (0.02, 0.12))]:
                path = os.path.join(tmp, f"spheres_{n}.toml")
                with open(path, "w") as f:
                    f.write(random_spheres(n, radius, [1920, 1080]))
                scenes.append((f"{n} random spheres", path, [1920, 1080]))
            for n in [1_000, 100_000]:
                path = os.path.join(tmp, f"dense_{n}.toml")
                with open(path, "w") as f:
                    f.write(constant_density(n, [1920, 1080]))
                scenes.append((f"{n} objects, constant density", path, [1920, 1080]))
            path = os.path.join(tmp, "opaque_100000.toml")
            with open(path, "w") as f:
                f.write(opaque(100_000, [1920, 1080]))
            scenes.append(("100000 objects, opaque", path, [1920, 1080]))
            path = os.path.join(tmp, "transformed_1000.toml")
            with open(path, "w") as f:
                f.write(transformed(1_000, [1920, 1080]))
            scenes.append(("1000 ellipsoids and oriented boxes", path, [1920, 1080]))
        rows = []
        out = os.path.join(tmp, "out")
        for name, path, size in scenes:
            rays = size[0] * size[1]
            mt = time_mitsuba(mi, dr, mitsuba_scene(mi, path, size, not a.per_shape), a.repeat)
            mrays, wall, j = time_tracer(a.binary, path, size, out, a.runs, a.tracer_args)
            m_mrays = rays / mt / 1e6
            rows.append((name, size, mrays, m_mrays, wall, mt, j))
        print(
            f"threads: tracer {rows[0][6]['threads']}, Mitsuba {dr.thread_count()} · "
            f"best of {a.runs} tracer runs and {a.repeat} Mitsuba render calls (after a warm-up) · "
            f"Mitsuba {'a plugin per object' if a.per_shape else 'grouped: one ellipsoids shape, one mesh'} · "
            f"CPU: {cpu_name()}"
        )
        print()
        print("| scene | size | tracer trace Mrays/s | kernel | BVH | tests/ray | nodes/ray | Mitsuba 3 llvm Mrays/s | ratio |")
        print("|---|---|---|---|---|---|---|---|---|")
        for name, size, mrays, m_mrays, wall, mt, j in rows:
            k = j.get("kernel", {})
            kernel = f"{k.get('name', '?')} {k.get('isa', '')}×{k.get('lanes', 1)} {j['precision']}"
            bvh = "yes" if j.get("accel", {}).get("bvh") else "no"
            cost = j.get("cost", {})
            tests = cost.get("intersection_tests_per_ray", float("nan"))
            nodes = cost.get("bvh_nodes_per_ray", float("nan"))
            print(
                f"| {name} | {size[0]}×{size[1]} | {mrays:.1f} | {kernel} | {bvh} | {tests:.2f} | {nodes:.3f} "
                f"| {m_mrays:.1f} | {mrays / m_mrays:.2f}× |"
            )
        print()
        print("| scene | tracer process, start to exit (s) | Mitsuba render call (s) | ratio |")
        print("|---|---|---|---|")
        for name, size, mrays, m_mrays, wall, mt, j in rows:
            print(f"| {name} | {wall:.3f} | {mt:.3f} | {wall / mt:.2f}× |")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
