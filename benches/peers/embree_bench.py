#!/usr/bin/env python3
"""Time Embree (through embreex) and, if installed, Mitsuba 3 on microsurf's own mesh and rays.

Usage: python embree_bench.py DIR [--repeats N] [--tiles K] [--threads T] [--mitsuba]

DIR is what `cargo bench --bench peer -- DIR` wrote: surface.ply (the periodic tile),
rays.npy (every ray segment of a simulated beam, in microsurf's tracing order), hits.npy
(microsurf's closest hits) and microsurf.json (microsurf's rates measured in the same run).

Embree does not know the surface is periodic, so the tile is repeated K x K times (default 3)
around the tile [0, 1)^2 that every ray starts in; that is what a user emulating the torus would
do. Rays are timed in microsurf's order ("coherent") and in a random order ("random"), on one
thread (embreex's `run` traces a batch on the calling thread) and on T threads (default:
microsurf's own count from microsurf.json): a thread pool over 16 contiguous chunks of the
batch, each traced by `run`, which releases the GIL. A hit is counted as agreeing with
microsurf when the primitive is a copy of the same tile triangle and the distances agree to
1e-4.

With --mitsuba, Mitsuba 3 is timed too: `llvm_ad_rgb` (its vectorised CPU variant, which needs
a system libLLVM: set DRJIT_LIBLLVM_PATH, e.g. to Debian's libLLVM-19.so.1) tracing the whole
batch with one `ray_intersect_preliminary` call on T threads, and `scalar_rgb` one ray per
Python call (a Python loop's rate, for reference).
"""
import argparse
import concurrent.futures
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


def pooled(trace, org, dirs, threads, chunks=16):
    """`trace(org, dirs)` over `chunks` contiguous chunks on `threads` threads, in order."""
    n = len(org)
    cuts = np.linspace(0, n, chunks + 1).astype(int)
    with concurrent.futures.ThreadPoolExecutor(threads) as pool:
        parts = pool.map(lambda k: trace(org[cuts[k]:cuts[k + 1]], dirs[cuts[k]:cuts[k + 1]]), range(chunks))
        return np.concatenate(list(parts))


def agreement(prim, tfar, hits, nt):
    """Share of rays whose closest hit is microsurf's: the same tile triangle (or both miss)
    and, where both hit, the same distance to 1e-4."""
    ours = hits[:, 0].astype(np.int64)
    theirs = np.where(prim >= 0, prim % nt, -1)
    same = theirs == ours
    both = (ours >= 0) & (theirs >= 0)
    close = np.zeros(len(ours), dtype=bool)
    close[both] = np.abs(tfar[both] - hits[both, 1]) < 1e-4
    return float((same & ((ours < 0) | close)).mean())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--tiles", type=int, default=3)
    ap.add_argument("--threads", type=int, default=0, help="threads for Embree's pool and Mitsuba's LLVM variant (default: microsurf's)")
    ap.add_argument("--mitsuba", action="store_true", help="also time Mitsuba 3 (llvm_ad_rgb and scalar_rgb)")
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
    threads = a.threads or int(ours["threads"])
    coherent, prim = median_rate(lambda: scene.run(org, dirs), n, a.repeats)
    random, _ = median_rate(lambda: scene.run(org_r, dirs_r), n, a.repeats)
    coherent_t, prim_t = median_rate(lambda: pooled(scene.run, org, dirs, threads), n, a.repeats)
    random_t, _ = median_rate(lambda: pooled(scene.run, org_r, dirs_r, threads), n, a.repeats)
    assert (prim_t == prim).all(), "the pooled run finds the one-thread run's triangles"
    res = scene.run(org, dirs, output=1)
    agree = agreement(res["primID"], res["tfar"], hits, nt)

    print(f"mesh: {nt} triangles in the tile, {len(tf)} in the {k}x{k} tiling; Embree build {build_s:.2f} s")
    print(f"rays: {n} segments (beam rays and every bounce); Embree agrees with microsurf on {100 * agree:.2f} %")
    print(f"{'':42} {'M rays/s':>10} {'microsurf / this':>18}")
    sim = ours["simulation_segments_per_s"]
    print(f"{'microsurf full simulation (' + str(ours['threads']) + ' threads)':42} {sim / 1e6:>10.3f}")
    print(f"{'microsurf closest-hit, coherent':42} {ours['closest_hit_per_s'] / 1e6:>10.3f}")
    print(f"{'microsurf closest-hit, random':42} {ours['closest_hit_shuffled_per_s'] / 1e6:>10.3f}")
    print(f"{'Embree closest-hit, coherent, 1 thread':42} {coherent / 1e6:>10.3f} {sim / coherent:>18.2f}")
    print(f"{'Embree closest-hit, random, 1 thread':42} {random / 1e6:>10.3f} {sim / random:>18.2f}")
    print(f"{f'Embree closest-hit, coherent, {threads} threads':42} {coherent_t / 1e6:>10.3f} {sim / coherent_t:>18.2f}")
    print(f"{f'Embree closest-hit, random, {threads} threads':42} {random_t / 1e6:>10.3f} {sim / random_t:>18.2f}")
    result = {
        "threads": threads,
        "embree_coherent_per_s": coherent,
        "embree_random_per_s": random,
        "embree_threads_coherent_per_s": coherent_t,
        "embree_threads_random_per_s": random_t,
        "agreement": agree,
    }

    if a.mitsuba:
        try:
            import mitsuba as mi
        except ImportError:
            print("mitsuba: not installed (pip install mitsuba)")
        else:
            llvm = mitsuba_llvm(mi, tv, tf, org, dirs, org_r, dirs_r, hits, nt, threads, a.repeats)
            if llvm is None:
                print("mitsuba llvm_ad_rgb: unavailable (set DRJIT_LIBLLVM_PATH to a system libLLVM)")
            else:
                (mc, mr, magree) = llvm
                print(f"{f'Mitsuba 3 llvm_ad_rgb, coherent, {threads} threads':42} {mc / 1e6:>10.3f} {sim / mc:>18.2f}")
                print(f"{f'Mitsuba 3 llvm_ad_rgb, random, {threads} threads':42} {mr / 1e6:>10.3f} {sim / mr:>18.2f}")
                print(f"Mitsuba 3 llvm_ad_rgb agrees with microsurf on {100 * magree:.2f} %")
                result.update({"mitsuba_llvm_coherent_per_s": mc, "mitsuba_llvm_random_per_s": mr, "mitsuba_llvm_agreement": magree})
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


def mitsuba_llvm(mi, tv, tf, org, dirs, org_r, dirs_r, hits, nt, threads, repeats):
    """Mitsuba 3's LLVM variant on the whole batch: (coherent rate, random rate, agreement),
    or None when the variant cannot start (no libLLVM)."""
    try:
        mi.set_variant("llvm_ad_rgb")
    except Exception:  # noqa: BLE001 (the variant raises when it finds no libLLVM)
        return None
    import drjit as dr

    dr.set_thread_count(threads)
    m = mi.Mesh("tile", len(tv), len(tf))
    params = mi.traverse(m)
    params["vertex_positions"] = mi.Float(tv.ravel())
    params["faces"] = mi.UInt32(tf.astype(np.uint32).ravel())
    params.update()
    ms = mi.load_dict({"type": "scene", "tile": m})

    def batch(o, d):
        return mi.Ray3f(mi.Point3f(*[mi.Float(o[:, i]) for i in range(3)]), mi.Vector3f(*[mi.Float(d[:, i]) for i in range(3)]))

    def trace(ray):
        pi = ms.ray_intersect_preliminary(ray)
        dr.eval(pi.t, pi.prim_index)
        dr.sync_thread()  # kernels run asynchronously: wait for the results
        return pi

    coherent_ray, random_ray = batch(org, dirs), batch(org_r, dirs_r)
    dr.eval(coherent_ray, random_ray)
    trace(coherent_ray)  # the first call compiles the kernel
    trace(random_ray)
    n = len(org)
    coherent, pi = median_rate(lambda: trace(coherent_ray), n, repeats)
    random, _ = median_rate(lambda: trace(random_ray), n, repeats)
    t = np.array(pi.t, dtype=np.float64)
    prim = np.where(np.isfinite(t), np.array(pi.prim_index, dtype=np.int64), -1)
    return coherent, random, agreement(prim, t, hits, nt)


if __name__ == "__main__":
    sys.exit(main())
