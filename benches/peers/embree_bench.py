#!/usr/bin/env python3
"""Time Embree (through embreex) and, if installed, Mitsuba 3 on microsurf's own mesh and rays.

Usage: python embree_bench.py DIR [--repeats N] [--tiles K] [--mitsuba]

DIR is what `cargo bench --bench peer -- DIR` wrote: surface.ply (the periodic tile),
rays.npy (every ray segment of a simulated beam, in microsurf's tracing order), hits.npy
(microsurf's closest hits) and microsurf.json (microsurf's rates measured in the same run).

Embree does not know the surface is periodic, so the tile is repeated K x K times (default 3)
around the tile [0, 1)^2 that every ray starts in; that is what a user emulating the torus would
do. Rays are timed in microsurf's order ("coherent") and in a random order ("random"). A hit is
counted as agreeing with microsurf when Embree's primitive is a copy of the same tile triangle
and the distances agree to 1e-4.
"""
import argparse
import json
import os
import sys
import time

import numpy as np


def read_ply(path):
    with open(path, "rb") as f:
        nv = nf = None
        while True:
            line = f.readline().decode("ascii").strip()
            if line.startswith("element vertex"):
                nv = int(line.split()[-1])
            elif line.startswith("element face"):
                nf = int(line.split()[-1])
            elif line == "end_header":
                break
        verts = np.frombuffer(f.read(nv * 24), dtype="<f8").reshape(nv, 3)
        face_dtype = np.dtype([("n", "u1"), ("i", "<i4", (3,))])
        faces = np.frombuffer(f.read(nf * face_dtype.itemsize), dtype=face_dtype)
    assert (faces["n"] == 3).all(), "triangles only"
    return verts, faces["i"].astype(np.int32)


def median_rate(fn, n, repeats):
    rates = []
    out = None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        rates.append(n / (time.perf_counter() - t))
    return float(np.median(rates)), out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--tiles", type=int, default=3)
    ap.add_argument("--mitsuba", action="store_true", help="also time Mitsuba 3 (scalar_rgb)")
    a = ap.parse_args()
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh

    verts, faces = read_ply(os.path.join(a.dir, "surface.ply"))
    rays = np.load(os.path.join(a.dir, "rays.npy"))
    hits = np.load(os.path.join(a.dir, "hits.npy"))
    ours = json.load(open(os.path.join(a.dir, "microsurf.json")))
    nt = len(faces)
    k = a.tiles
    offsets = [(dx, dy) for dy in range(-(k // 2), k - k // 2) for dx in range(-(k // 2), k - k // 2)]
    tv = np.concatenate([verts + np.array([dx, dy, 0.0]) for dx, dy in offsets]).astype(np.float32)
    tf = np.concatenate([faces + i * len(verts) for i in range(len(offsets))]).astype(np.int32)
    scene = rtcs.EmbreeScene()
    t = time.perf_counter()
    TriangleMesh(scene, tv, tf)
    # The first query commits the scene (builds the BVH); time it apart from tracing.
    scene.run(rays[:1, :3].copy(), rays[:1, 3:].copy())
    build_s = time.perf_counter() - t
    org = np.ascontiguousarray(rays[:, :3])
    dirs = np.ascontiguousarray(rays[:, 3:])
    n = len(rays)
    perm = np.random.default_rng(1).permutation(n)
    org_r, dirs_r = org[perm], dirs[perm]
    coherent, prim = median_rate(lambda: scene.run(org, dirs), n, a.repeats)
    random, _ = median_rate(lambda: scene.run(org_r, dirs_r), n, a.repeats)
    res = scene.run(org, dirs, output=1)
    ours_tri = hits[:, 0].astype(np.int64)
    their_tri = np.where(res["primID"] >= 0, res["primID"] % nt, -1)
    same_tri = their_tri == ours_tri
    both = (ours_tri >= 0) & (their_tri >= 0)
    same_t = np.abs(res["tfar"][both] - hits[both, 1]) < 1e-4
    agree = (same_tri & ((ours_tri < 0) | np.isin(np.arange(n), np.nonzero(both)[0][same_t]))).mean()

    print(f"mesh: {nt} triangles in the tile, {len(tf)} in the {k}x{k} tiling; Embree build {build_s:.2f} s")
    print(f"rays: {n} segments (beam rays and every bounce); Embree agrees with microsurf on {100 * agree:.2f} %")
    print(f"{'':42} {'M rays/s':>10} {'microsurf / this':>18}")
    sim = ours["simulation_segments_per_s"]
    print(f"{'microsurf full simulation (' + str(ours['threads']) + ' threads)':42} {sim / 1e6:>10.3f}")
    print(f"{'microsurf closest-hit, coherent':42} {ours['closest_hit_per_s'] / 1e6:>10.3f}")
    print(f"{'microsurf closest-hit, random':42} {ours['closest_hit_shuffled_per_s'] / 1e6:>10.3f}")
    print(f"{'Embree closest-hit, coherent (embreex)':42} {coherent / 1e6:>10.3f} {sim / coherent:>18.2f}")
    print(f"{'Embree closest-hit, random (embreex)':42} {random / 1e6:>10.3f} {sim / random:>18.2f}")
    result = {"embree_coherent_per_s": coherent, "embree_random_per_s": random, "agreement": agree}

    if a.mitsuba:
        try:
            import mitsuba as mi
        except ImportError:
            print("mitsuba: not installed (pip install mitsuba)")
        else:
            mi.set_variant("scalar_rgb")
            m = mi.Mesh("tile", len(tv), len(tf))
            params = mi.traverse(m)
            params["vertex_positions"] = tv.ravel()
            params["faces"] = tf.astype(np.uint32).ravel()
            params.update()
            ms = mi.load_dict({"type": "scene", "tile": m})
            sub = min(n, 20000)

            def trace_mitsuba():
                for i in range(sub):
                    o, d = org[i], dirs[i]
                    ms.ray_intersect(mi.Ray3f(mi.Point3f(*o), mi.Vector3f(*d)))

            mrate, _ = median_rate(trace_mitsuba, sub, max(1, a.repeats // 2))
            print(f"{'Mitsuba 3 ray_intersect, scalar_rgb (1 ray per Python call)':42} {mrate / 1e6:>10.3f} {sim / mrate:>18.2f}")
            result["mitsuba_scalar_per_s"] = mrate
    json.dump(result, open(os.path.join(a.dir, "peers.json"), "w"), indent=2)


if __name__ == "__main__":
    sys.exit(main())
