"""The .npz export read by NumPy: every array equals table.csv exactly.

    python3 tests/clients/npz_numpy.py RUN_DIR EXPORT.npz

Reads table.csv with the csv module (not microsurf's reader) and the archive with numpy.load
(allow_pickle=False), and exits 1 on the first difference.
"""
import csv
import json
import sys

import numpy as np


def main(run_dir, npz_path):
    z = np.load(npz_path, allow_pickle=False)
    brdf, stderr, stderr_ray, rays = z["brdf"], z["stderr"], z["stderr_ray"], z["rays"]
    assert brdf.dtype == np.float64 and rays.dtype == np.uint64, (brdf.dtype, rays.dtype)
    ni, nt, np_, nc = brdf.shape
    assert stderr.shape == brdf.shape == stderr_ray.shape, (stderr.shape, brdf.shape)
    assert rays.shape == (ni, nt, np_), rays.shape
    channels = [str(c) for c in z["channels"]]
    assert len(channels) == nc, channels
    scene = json.loads(str(z["scene_json"][()]))
    assert scene["material"]["channels"] == channels, scene["material"]
    te, pe = z["theta_o_edges_deg"], z["phi_o_edges_deg"]
    assert te.shape == (nt + 1,) and te[0] == 0 and te[-1] == 90, te
    assert pe.shape == (np_ + 1,) and pe[0] == 0 and pe[-1] == 360, pe
    theta_i, phi_i = list(z["theta_i_deg"]), list(z["phi_i_deg"])
    rows = 0
    incident = {}
    with open(f"{run_dir}/table.csv", newline="") as f:
        for r in csv.DictReader(f):
            key = (float(r["theta_i_deg"]), float(r["phi_i_deg"]))
            if key not in incident:
                incident[key] = len(incident)
                i = incident[key]
                assert (theta_i[i], phi_i[i]) == key, (theta_i[i], phi_i[i], key)
            i = incident[key]
            # Bin indices from the edges: table.csv rounds them to a nanodegree.
            t = int(np.argmin(np.abs(te[:-1] - float(r["theta_o_min_deg"]))))
            p = int(np.argmin(np.abs(pe[:-1] - float(r["phi_o_min_deg"]))))
            assert abs(te[t] - float(r["theta_o_min_deg"])) < 1e-8
            assert abs(pe[p] - float(r["phi_o_min_deg"])) < 1e-8
            c = channels.index(r["channel"])
            for name, arr in (("brdf", brdf), ("stderr", stderr), ("stderr_ray", stderr_ray)):
                want = float(r[name])
                got = arr[i, t, p, c]
                if got != want:
                    sys.exit(f"FAIL: {name}[{i},{t},{p},{c}] = {got!r}, table.csv has {want!r}")
            if int(rays[i, t, p]) != int(r["rays"]):
                sys.exit(f"FAIL: rays[{i},{t},{p}] = {rays[i, t, p]}, table.csv has {r['rays']}")
            rows += 1
    assert rows == ni * nt * np_ * nc, (rows, brdf.shape)
    assert len(incident) == ni
    print(f"PASS: {npz_path}: {rows} table.csv rows equal the NumPy arrays exactly")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
