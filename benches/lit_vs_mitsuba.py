#!/usr/bin/env python3
"""Lit rays, tracer against Mitsuba 3, in one run: `python3 benches/lit_vs_mitsuba.py`.

The scene: the 100 random spheres of `benches/vs_mitsuba.py` (seed 2026, radii 0.2 to
0.8), each reflecting 30 %, lit by 3 point lights, at 1920 × 1080.

tracer (`--stage render --shading phong`, the release binary) is run twice:
  * `--depth 0`: primary rays, then the lit pass with its shadow rays only;
  * `--depth 1`: the same, plus one reflected ray a hit and that hit's shadow rays.
`render.json` gives the primary rays' Mrays/s and the lit pass's rays and seconds. The
shadow-ray rate is the depth-0 lit pass's shadow rays over its seconds (the shading of
every hit is in those seconds too: a lower bound of the rays' own rate), and, beside it,
over their own time (`primary_shadow_seconds`: the rays' set-up from the hits, the blocks'
beams, walks and tests), and over the part after the set-up (`primary_shadow_trace_seconds`:
the beams, walks and tests of given rays); the secondary
rate is the depth-1 pass's extra rays (reflected, and their shadow rays) over its extra
seconds.

Mitsuba 3 (variant `llvm_ad_rgb`) renders the same spheres in one `ellipsoids` shape with a
`diffuse` BSDF and 3 `point` emitters by its `path` integrator with `max_depth` 2 and
`hide_emitters`: direct lighting only, one sample at each pixel centre. It has no Phong
model and no mirror term, and what it sends differs: at each hit it samples *one* of
the lights (tracer sends a shadow ray to each) and traces one BSDF-sampled ray (to find
emitters by multiple importance sampling; it finds none, the lights being points). Its
rays are counted as one a pixel plus two a hit pixel (the hit pixels are tracer's count
of primary hits, the same geometry). The comparison is in rays a second.

Mitsuba is not a dependency: `pip install mitsuba` first; without it the script says so
and exits 0. Its `path` integrator needs Dr.Jit's LLVM backend on LLVM 16 or newer: on
LLVM 15 (Debian 12's default) the kernel fails to compile (`Cannot select: fminimum`).
On Debian 12: `apt-get install libllvm19`, then run with
`DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1`. Machines vary by about ±20 % between runs; compare ratios from one run.
"""

import json
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vs_mitsuba  # noqa: E402  (the shared scene generator and loaders)

ROOT = vs_mitsuba.ROOT
SIZE = [1920, 1080]
LIGHTS = [[6.0, 8.0, 10.0], [-8.0, 4.0, 6.0], [0.0, -6.0, 8.0]]
REFLECT = 0.3


def lit_scene():
    """TOML of the lit benchmark scene."""
    text = vs_mitsuba.random_spheres(100, (0.2, 0.8), SIZE)
    text = text.replace("[[sphere]]", f"[[sphere]]\nreflect = [{REFLECT}, {REFLECT}, {REFLECT}]")
    # A top-level key comes before every table; the lights' tables go at the end.
    lights = "".join(
        f"[[light]]\nkind = \"point\"\nposition = [{p[0]}, {p[1]}, {p[2]}]\nintensity = 0.4\n" for p in LIGHTS
    )
    return 'shading = "phong"\n' + text + lights


def tracer_run(binary, scene, out, depth, repeat):
    """The best (fastest lit pass) render.json of `repeat` runs at `depth`."""
    best = None
    for _ in range(repeat):
        subprocess.run(
            [binary, "--stage", "render", "--scene", scene, "--out", out, "--depth", str(depth)],
            check=True,
            stderr=subprocess.DEVNULL,
        )
        with open(os.path.join(out, "render.json")) as f:
            j = json.load(f)
        if best is None or j["lit"]["seconds"] < best["lit"]["seconds"]:
            best = j
    return best


def main():
    try:
        import drjit as dr
        import mitsuba as mi
    except ImportError:
        print("Mitsuba 3 is not installed (pip install mitsuba): skipped")
        return 0
    mi.set_variant("llvm_ad_rgb")
    binary = os.path.join(ROOT, "target", "release", "tracer")
    if not os.path.exists(binary):
        subprocess.run(["cargo", "build", "--release"], cwd=ROOT, check=True)
    repeat = 3
    with tempfile.TemporaryDirectory(prefix="tracer-lit-") as tmp:
        scene = os.path.join(tmp, "lit.toml")
        with open(scene, "w") as f:
            f.write(lit_scene())
        out = os.path.join(tmp, "out")
        d0 = tracer_run(binary, scene, out, 0, repeat)
        d1 = tracer_run(binary, scene, out, 1, repeat)
        # The pixels that see a sphere: the shadow stage counts them.
        subprocess.run(
            [binary, "--stage", "shadow", "--scene", scene, "--out", out],
            check=True,
            stderr=subprocess.DEVNULL,
        )
        with open(os.path.join(out, "shadow.json")) as f:
            hits = json.load(f)["scene"]["hit_pixels"]
        cam, spheres, _ = vs_mitsuba.load_scene(scene)
        T = mi.ScalarTransform4f
        data = []
        for s in spheres:
            r = float(s["radius"])
            data += [float(x) for x in s["center"]] + [r, r, r, 0.0, 0.0, 0.0, 1.0]
        d = {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": 2, "hide_emitters": True},
            "sensor": {
                "type": "perspective",
                "fov": float(cam["fov_y"]),
                "fov_axis": "y",
                "to_world": T().look_at(origin=cam["eye"], target=cam["coi"], up=cam["up"]),
                "film": {
                    "type": "hdrfilm",
                    "width": SIZE[0],
                    "height": SIZE[1],
                    "rfilter": {"type": "box"},
                },
                "sampler": {"type": "stratified", "sample_count": 1, "jitter": False},
            },
            "spheres": {
                "type": "ellipsoids",
                "extent": 1.0,
                "data": mi.TensorXf(data, shape=(len(spheres), 10)),
                "bsdf": {"type": "diffuse"},
            },
        }
        for k, p in enumerate(LIGHTS):
            d[f"light{k}"] = {"type": "point", "position": p, "intensity": {"type": "rgb", "value": 40.0}}
        ms = mi.load_dict(d)
        seconds = vs_mitsuba.time_mitsuba(mi, dr, ms, repeat)

    pixels = SIZE[0] * SIZE[1]
    primary = d0["mrays_per_second"]
    shadow = d0["lit"]["shadow_rays"] / d0["lit"]["seconds"] / 1e6
    own = d0["lit"]["primary_shadow_mrays_per_second"]
    traced = d0["lit"]["primary_shadow_trace_mrays_per_second"]
    extra_rays = (d1["lit"]["shadow_rays"] + d1["lit"]["secondary_rays"]) - d0["lit"]["shadow_rays"]
    extra_seconds = d1["lit"]["seconds"] - d0["lit"]["seconds"]
    secondary = extra_rays / max(extra_seconds, 1e-9) / 1e6
    trace_seconds = d1["seconds"]["trace"]
    tracer_rays = pixels + d1["lit"]["shadow_rays"] + d1["lit"]["secondary_rays"]
    tracer_rate = tracer_rays / (trace_seconds + d1["lit"]["seconds"]) / 1e6
    mitsuba_rays = pixels + 2 * hits
    mitsuba_rate = mitsuba_rays / seconds / 1e6
    print(f"scene: 100 random spheres, reflect {REFLECT}, 3 point lights, {SIZE[0]}x{SIZE[1]}, "
          f"{d0['precision']}, {d0['threads']} threads, kernel {d0['kernel']['name']} {d0['kernel']['isa']}; {vs_mitsuba.cpu_name()}")
    print(f"tracer primary rays            {primary:8.1f} Mrays/s")
    print(f"tracer shadow rays (depth 0)   {shadow:8.1f} Mrays/s  ({d0['lit']['shadow_rays']} rays in {d0['lit']['seconds']:.3f} s, shading included)")
    print(f"tracer shadow rays, own time   {own:8.1f} Mrays/s  ({d0['lit']['primary_shadow_rays']} rays in {d0['lit']['primary_shadow_seconds']:.4f} s: set-up, beams, walks and tests)")
    print(f"tracer shadow rays, traced     {traced:8.1f} Mrays/s  (the same rays in {d0['lit']['primary_shadow_trace_seconds']:.4f} s: beams, walks and tests, after their set-up)")
    print(f"tracer secondary (depth 1)     {secondary:8.1f} Mrays/s  ({extra_rays} more rays in {extra_seconds:.3f} s)")
    print(f"tracer, all rays at depth 1    {tracer_rate:8.1f} Mrays/s  ({tracer_rays} rays)")
    print(f"Mitsuba path, max_depth 2      {mitsuba_rate:8.1f} Mrays/s  ({mitsuba_rays} rays in {seconds:.3f} s)")
    print(f"ratio, all rays                {tracer_rate / mitsuba_rate:8.2f}x")
    print(f"shadow / primary               {shadow / primary:8.3f}  (own time: {own / primary:.3f}; traced: {traced / primary:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
