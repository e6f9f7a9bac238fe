"""The RGL .bsdf export read by Mitsuba 3's `measured` plugin.

    python tests/clients/rgl_mitsuba.py RUN_DIR EXPORT.bsdf [SPHERE.png]

1. Loads the file with mi.load_dict({"type": "measured", ...}) in the scalar_spectral variant
   (the plugin needs a spectral variant).
2. Evaluates bsdf.eval at the centre of every bin of table.csv (read with the csv module), at
   the channel's wavelength, with si.wi the run's incident direction, and divides by cos θo.
3. Checks each value against the table within a derived tolerance. The file holds, at each
   node of its grid (NODES x NODES in half-vector space), the table's bilinear interpolation
   between bin centres, for an isotropic surface made even in φo - φi (at θi = 0 the mean
   over φo); the plugin
   interpolates between nodes. So at a bin centre wo it returns a convex combination of table
   values of bins whose centres lie within R of wo (isotropic: or of its mirror image about
   the plane of incidence): R = a node cell's diagonal in ωm doubled by the reflection plus a bin's diagonal
   (10 % margin); near the pole also the first ring (the export blends toward its mean), and at
   θi = 0 of an isotropic surface whole rows. (An anisotropic file has a φi axis, and its θi = 0
   slices hold the mean of the run's θi = 0 tables, one direction whatever φi: the envelope
   spans all of them, checked once, at φi = 0, the slice the plugin takes.) On top, float32 storage and the plugin's D/(4σ) factor between nodes,
   whose overshoot is at most (r + 1/r - 2)/4 for a node-to-node ratio r of the stored D (the
   export's floor on D keeps r near 1 where the BRDF is not single-scattering-shaped): the
   relative slack EPS. A value outside [min (1 - EPS) - ABS, max (1 + EPS) + ABS] fails.
   Two sums over the bins of each incident direction and channel, with Ω⊥ each bin's projected
   solid angle: the albedo Σ (mitsuba - table) Ω⊥ within 2 % of the table's albedo (the
   export keeps energy), and Σ |mitsuba - even table| Ω⊥ within (2/√π) Σ stderr Ω⊥ plus 1 % of
   the albedo: interpolation moves noise between bins, and at worst puts a neighbour's value
   in place of a bin's, a difference of two independent errors σ whose mean size is
   (2/√π) σ.
4. Mitsuba's own roughconductor, loaded with each Mitsuba entry of compare.json's `renderers`
   (and the scene's conductor n, k at the compared channel), is evaluated at the same bin
   centres: its relative RMS error against the table must be the fit's own within 5 % (+0.005),
   so the parameters mean in Mitsuba what they meant in the fit.
5. Renders a sphere under a directional light with the material (64 x 64 pixels; 256 x 256 when
   a third argument names the PNG to write) and checks the image is finite and lit.

Exits 1 with the first failure.
"""
import csv
import json
import math
import sys

import mitsuba as mi
import numpy as np

EPS = 0.03
ABS = 1e-4
ALBEDO_REL = 0.02
L1_REL = 0.01
NODES = 128
FIT_REL = 0.05


def wavelengths(channels):
    if len(channels) == 1:
        return [550.0]
    names = {"r": 612.0, "g": 549.0, "b": 465.0}
    out = []
    for c in channels:
        if c.lower() in names:
            out.append(names[c.lower()])
        else:
            out.append(float(c[:-2]))
    return out


def direction(theta_deg, phi_deg):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return [math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)]


def check_renderer_fits(run_dir, channels, waves):
    """Mitsuba's own roughconductor with compare.json's renderer parameters reproduces the fit."""
    try:
        with open(f"{run_dir}/compare.json") as f:
            comparison = json.load(f)
    except FileNotFoundError:
        sys.exit(f"FAIL: {run_dir}/compare.json is missing (the run should compare)")
    with open(f"{run_dir}/run.json") as f:
        material = json.load(f)["scene"]["material"]
    if material["fresnel"] != "conductor":
        sys.exit("FAIL: the renderer-fit check needs a conductor scene (roughconductor's n, k)")
    ch = comparison["channel"]
    c = material["channels"].index(ch)
    lam = waves[channels.index(ch)]
    rows = []
    with open(f"{run_dir}/table.csv", newline="") as f:
        for r in csv.DictReader(f):
            if r["channel"] == ch and int(r["rays"]) >= comparison["min_rays"]:
                rows.append(r)
    flat = lambda v: {"type": "spectrum", "value": [(360.0, v), (830.0, v)]}
    fresnel = {"eta": flat(material["eta"][c]), "k": flat(material["k"][c])}
    ctx = mi.BSDFContext()
    checked = 0
    for entry in comparison["renderers"]:
        if entry["renderer"] != "mitsuba3":
            continue
        bsdf = mi.load_dict({"type": "roughconductor", **entry["parameters"], **fresnel})
        num = den = 0.0
        for r in rows:
            t0, t1 = float(r["theta_o_min_deg"]), float(r["theta_o_max_deg"])
            p0, p1 = float(r["phi_o_min_deg"]), float(r["phi_o_max_deg"])
            wo = direction((t0 + t1) / 2, (p0 + p1) / 2)
            si = mi.SurfaceInteraction3f()
            si.wi = mi.Vector3f(direction(float(r["theta_i_deg"]), float(r["phi_i_deg"])))
            si.wavelengths = mi.Spectrum([lam] * 4)
            got = bsdf.eval(ctx, si, mi.Vector3f(wo))[0] / wo[2]
            sim = float(r["brdf"])
            omega = math.radians(p1 - p0) * (math.sin(math.radians(t1)) ** 2 - math.sin(math.radians(t0)) ** 2) / 2
            num += omega * ((got - sim) / sim) ** 2
            den += omega
        rms = math.sqrt(num / den)
        want = entry["rel_rms"]
        print(f"Mitsuba roughconductor {entry['parameters']}: rel RMS {rms:.4f} against the table, "
              f"the {entry['from_fit']} fit {want:.4f}")
        # compare.json's rel RMS averages the model over each bin; here it is evaluated at the
        # bin centre, which differs by a few per cent of it.
        if abs(rms - want) > FIT_REL * want + 0.005:
            sys.exit(f"FAIL: Mitsuba's roughconductor with {entry['parameters']} does not reproduce "
                     f"the {entry['from_fit']} fit: rel RMS {rms:.4f}, the fit's {want:.4f}")
        checked += 1
    if checked < 2:
        sys.exit(f"FAIL: compare.json names {checked} Mitsuba materials, expected the Beckmann and GGX fits")


def main(run_dir, bsdf_path, png=None):
    mi.set_variant("scalar_spectral")
    bsdf = mi.load_dict({"type": "measured", "filename": bsdf_path})
    # table[(θi, φi)][channel][(t, p)] = brdf; edges from the rows.
    table, errors, edges_t, edges_p, channels = {}, {}, set(), set(), []
    with open(f"{run_dir}/table.csv", newline="") as f:
        for r in csv.DictReader(f):
            key = (float(r["theta_i_deg"]), float(r["phi_i_deg"]))
            ch = r["channel"]
            if ch not in channels:
                channels.append(ch)
            t0, t1 = float(r["theta_o_min_deg"]), float(r["theta_o_max_deg"])
            p0, p1 = float(r["phi_o_min_deg"]), float(r["phi_o_max_deg"])
            edges_t.add((t0, t1))
            edges_p.add((p0, p1))
            table.setdefault(key, {}).setdefault(ch, {})[(t0, p0)] = float(r["brdf"])
            errors.setdefault(key, {}).setdefault(ch, {})[(t0, p0)] = float(r["stderr"])
    rows = sorted(edges_t)
    cols = sorted(edges_p)
    nt, np_ = len(rows), len(cols)
    waves = wavelengths(channels)
    ctx = mi.BSDFContext()
    with open(f"{run_dir}/run.json") as f:
        surface = json.load(f)["scene"]["surface"]
    isotropic = surface["alpha_x"] == surface["alpha_y"]
    # Bin centres as unit vectors, row-major, and their polar angles.
    dt, dp = math.radians(90 / nt), math.radians(360 / np_)
    centre_t = np.repeat((np.arange(nt) + 0.5) * dt, np_)
    centre_p = np.tile((np.arange(np_) + 0.5) * dp, nt)
    centres = np.stack([np.sin(centre_t) * np.cos(centre_p), np.sin(centre_t) * np.sin(centre_p), np.cos(centre_t)], 1)

    def pc_of(w):
        return math.degrees(math.atan2(w[1], w[0]))

    def envelope(wi, wo, tc, row):
        """The bins whose values the file's value at (wi, wo) can mix (module notes, step 3)."""
        wi, wo = np.array(wi), np.array(wo)
        m = (wi + wo) / np.linalg.norm(wi + wo)
        theta_m = math.acos(min(m[2], 1.0))
        u = math.sqrt(2 * theta_m / math.pi)
        du = 1 / (NODES - 1)
        # A node cell's diagonal in ωm, doubled by the reflection, and a bin's diagonal.
        dm = math.hypot(math.pi * (u + du) * du, math.sin(theta_m + math.pi * (u + du) * du) * 2 * math.pi * du)
        t = math.radians(tc)
        radius = 1.1 * (2 * dm + math.hypot(dt, math.sin(min(t + dt, math.pi / 2)) * dp))
        if isotropic and wi[2] > 1 - 1e-12:
            # θi = 0: the file holds the mean over φo, so whole rows within reach in θo.
            return np.abs(centre_t - t) <= radius + dt
        cos_r = math.cos(radius)
        mask = centres @ wo >= cos_r
        if isotropic:
            # The mirror image of wo about the plane of incidence.
            mirror = np.array(direction(tc, 2 * math.degrees(math.atan2(wi[1], wi[0])) - pc_of(wo)))
            mask |= centres @ mirror >= cos_r
        if t - radius < dt / 2:
            # Near the pole the export blends toward the mean of the first ring.
            mask |= centre_t < dt
        return mask
    checked = 0
    for (ti, pi), per_channel in table.items():
        if not isotropic and ti == 0 and pi != 0:
            # The same direction as θi = 0, φi = 0, the slice the plugin takes for it.
            continue
        wi = direction(ti, pi)
        for ch, lam in zip(channels, waves):
            vals = per_channel[ch]
            grid = [[vals[(rows[a][0], cols[b][0])] for b in range(np_)] for a in range(nt)]
            grid_arr = np.array(grid).ravel()
            if not isotropic and ti == 0:
                # The file's θi = 0 slices hold the mean of every θi = 0 table (one direction):
                # the envelope spans all of them.
                same = [
                    np.array([[table[k][ch][(rows[a][0], cols[b][0])] for b in range(np_)] for a in range(nt)]).ravel()
                    for k in table if k[0] == 0
                ]
                grid_arr = np.stack(same)
            albedo = err = signed = noise = 0.0
            for a in range(nt):
                for b in range(np_):
                    tc = (rows[a][0] + rows[a][1]) / 2
                    pc = (cols[b][0] + cols[b][1]) / 2
                    wo = direction(tc, pc)
                    si = mi.SurfaceInteraction3f()
                    si.wi = mi.Vector3f(wi)
                    si.wavelengths = mi.Spectrum([lam] * 4)
                    got = bsdf.eval(ctx, si, mi.Vector3f(wo))[0] / wo[2]
                    near = grid_arr[..., envelope(wi, wo, tc, a)]
                    lo, hi = near.min() * (1 - EPS) - ABS, near.max() * (1 + EPS) + ABS
                    if not (lo <= got <= hi) or not math.isfinite(got):
                        sys.exit(
                            f"FAIL: theta_i={ti} phi_i={pi} channel {ch} bin theta_o={tc} "
                            f"phi_o={pc}: Mitsuba gives {got}, the table {grid[a][b]} "
                            f"(its neighbourhood spans {near.min()} .. {near.max()})"
                        )
                    t0, t1 = map(math.radians, rows[a])
                    omega = math.radians(cols[b][1] - cols[b][0]) * (math.sin(t1) ** 2 - math.sin(t0) ** 2) / 2
                    # The table made even as the file is: the mean with the mirror bin, or at
                    # θi = 0 over the row.
                    mirror = round((2 * pi - pc) / (360 / np_) - 0.5) % np_
                    if not isotropic and ti == 0:
                        even = grid_arr[:, a * np_ + b].mean()
                    elif not isotropic:
                        even = grid[a][b]
                    elif ti == 0:
                        even = sum(grid[a]) / np_
                    else:
                        even = (grid[a][b] + grid[a][mirror]) / 2
                    albedo += grid[a][b] * omega
                    noise += errors[(ti, pi)][ch][(rows[a][0], cols[b][0])] * omega
                    signed += (got - grid[a][b]) * omega
                    err += abs(got - even) * omega
                    checked += 1
            l1_bound = 2 / math.sqrt(math.pi) * noise + L1_REL * albedo
            if abs(signed) > ALBEDO_REL * albedo or err > l1_bound:
                sys.exit(
                    f"FAIL: theta_i={ti} channel {ch}: Mitsuba's albedo differs from the "
                    f"table's ({albedo:.4g}) by {signed:.4g} (at most {ALBEDO_REL:.0%} allowed), "
                    f"or the albedo of |Mitsuba - even table| is {err:.4g} (at most {l1_bound:.4g})"
                )
            print(
                f"theta_i={ti:5.1f} {ch}: albedo {albedo:.4f}, Mitsuba - table {signed / albedo:+.2%}, "
                f"|Mitsuba - even table| {err / albedo:.2%} (noise {noise / albedo:.2%})"
            )
    print(f"{checked} bin values within the interpolation bound")

    check_renderer_fits(run_dir, channels, waves)

    # The view and light of the first column of microsurf's spheres.png: camera at (0, 0, 6)
    # with a field of view 6 % wider than the sphere, parallel light from (-1, 1, 1.2) with
    # irradiance 2, and its tone map (Reinhard, then a 1/2.2 power).
    size, spp = (240, 256) if png else (64, 16)
    fov = math.degrees(2 * math.asin(1 / 6) * 1.06)
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 2, "hide_emitters": True},
        "sensor": {
            "type": "perspective",
            "fov": fov,
            "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 6], target=[0, 0, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": size, "height": size},
            "sampler": {"type": "independent", "sample_count": spp},
        },
        "sphere": {"type": "sphere", "bsdf": {"type": "measured", "filename": bsdf_path}},
        "light": {"type": "directional", "direction": [1.0, -1.0, -1.2], "irradiance": 2.0},
        # spheres.png adds 0.02 to every radiance; a dim sky does about that here.
        **({"sky": {"type": "constant", "radiance": 0.02}} if png else {}),
    })
    pixels = np.array(mi.render(scene))
    if not (np.all(np.isfinite(pixels)) and np.all(pixels >= 0)):
        sys.exit("FAIL: the rendered sphere has a negative or non-finite pixel")
    lit = int(np.sum(pixels[:, :, 0] > 1e-3))
    if lit < 0.1 * size * size:
        sys.exit(f"FAIL: only {lit} pixels of the rendered sphere are lit")
    print(f"rendered a {size} x {size} sphere: {lit} lit pixels, mean {pixels.mean():.4f}")
    if png:
        shown = (pixels / (1 + pixels)) ** (1 / 2.2)
        bitmap = mi.Bitmap(shown.astype(np.float32)).convert(
            mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, srgb_gamma=False
        )
        bitmap.write(png)
        print(f"wrote {png}")


if __name__ == "__main__":
    main(*sys.argv[1:])
