#!/usr/bin/python3
"""SemanticKITTI HDL-64E scans thinned to the HDL-32E's (or VLP-16's) ring spacing, for the
HDL-32E and VLP-16 models.

Usage: tests/eval/thin_rings.py [--sensor hdl32e|vlp16] OUT_DIR [SEQUENCE_DIR ...]
(default: hdl32e, the five sequences of ../shared/data/semantickitti/sequences)
There are no labelled HDL-32E scans. The HDL-32E's 32 lasers lie 1.33 deg apart (-30.67 to
+10.67 deg), the HDL-64E's about 0.3-0.5 deg (-24.8 to +2 deg), so an HDL-64E scan holds about
three times the rings an HDL-32E puts on the same ground. For every HDL-32E elevation inside
the HDL-64E's field of view (20 of the 32) this keeps the one ring nearest to it, with its
labels, and drops the others: the rings' spacing on the ground, the points per cell and the
scan lines are then those of an HDL-32E at the KITTI car's mounting height. The VLP-16's 16
lasers lie 2 deg apart (-15 to +15 deg): 9 or 10 of its elevations lie inside the HDL-64E's
field of view (-15 to +1 deg, and +3 deg where a scan's top ring lies above 2.7 deg), and the
rings nearest them are kept.
KITTI's files are ring-major: a ring ends where the azimuth wraps round (a wrap within the
first 1,000 returns of a ring, from the few returns near the cut, does not start a new ring).
Writes OUT_DIR/NN/velodyne/*.bin, OUT_DIR/NN/labels/*.label and copies calib.txt, poses.txt
and times.txt, so that `terraind train --sequence` and `terraind eval --sequence` read them.
"""
import os, sys
import numpy as np

HDL32E_ELEVATIONS_DEG = -30.67 + 1.333 * np.arange(32)
VLP16_ELEVATIONS_DEG = -15.0 + 2.0 * np.arange(16)
ELEVATIONS_DEG = {"hdl32e": HDL32E_ELEVATIONS_DEG, "vlp16": VLP16_ELEVATIONS_DEG}


def rings(p):
    """Ring index of each point of a ring-major scan."""
    az = np.arctan2(p[:, 1], p[:, 0])
    jumps = np.nonzero(np.abs(np.diff(az)) > np.pi)[0] + 1
    starts = [0]
    for j in jumps:
        if j - starts[-1] > 1000: starts.append(j)
    r = np.zeros(len(p), dtype=np.int64)
    r[np.array(starts[1:], dtype=np.int64)] = 1
    return np.cumsum(r)


def thin(p, elevations=HDL32E_ELEVATIONS_DEG):
    """Mask of the points of the rings kept."""
    ring = rings(p)
    n = int(ring.max()) + 1
    cnt = np.bincount(ring, minlength=n)
    elev = np.full(n, np.nan)
    for r in range(n):
        if cnt[r] > 500:
            q = p[ring == r]
            elev[r] = np.degrees(np.arctan2(q[:, 2], np.hypot(q[:, 0], q[:, 1]))).mean()
    ok = np.isfinite(elev)
    lo, hi = np.nanmin(elev), np.nanmax(elev)
    keep = set()
    for t in elevations:
        if lo - 0.3 <= t <= hi + 0.3:
            keep.add(int(np.nanargmin(np.where(ok, np.abs(elev - t), np.inf))))
    return np.isin(ring, sorted(keep)), n, len(keep)


def main():
    args = sys.argv[1:]
    sensor = "hdl32e"
    if len(args) >= 2 and args[0] == "--sensor":
        sensor = args[1]
        args = args[2:]
        if sensor not in ELEVATIONS_DEG: sys.exit(f"--sensor: {sensor} is not one of hdl32e, vlp16")
    if not args or args[0].startswith("-"):
        sys.exit(__doc__)
    out = args[0]
    seqs = args[1:] or [f"../shared/data/semantickitti/sequences/{s}" for s in ("00", "01", "03", "04", "10")]
    for sd in seqs:
        name = os.path.basename(os.path.normpath(sd))
        od = os.path.join(out, name)
        os.makedirs(os.path.join(od, "velodyne"), exist_ok=True)
        os.makedirs(os.path.join(od, "labels"), exist_ok=True)
        for f in ("calib.txt", "poses.txt", "times.txt"):
            if os.path.exists(os.path.join(sd, f)):
                with open(os.path.join(sd, f), "rb") as a, open(os.path.join(od, f), "wb") as b: b.write(a.read())
        total = kept = 0
        for fn in sorted(os.listdir(os.path.join(sd, "velodyne"))):
            if not fn.endswith(".bin"): continue
            stem = fn[:-4]
            p = np.fromfile(os.path.join(sd, "velodyne", fn), dtype=np.float32).reshape(-1, 4)
            lab = np.fromfile(os.path.join(sd, "labels", stem + ".label"), dtype=np.uint32)
            if len(lab) != len(p): sys.exit(f"{sd}/{stem}: {len(p)} points but {len(lab)} labels")
            m, n, k = thin(p, ELEVATIONS_DEG[sensor])
            if n < 60: sys.exit(f"{sd}/{fn}: {n} rings found, expected 64 (not a ring-major HDL-64E scan?)")
            p[m].tofile(os.path.join(od, "velodyne", fn))
            lab[m].tofile(os.path.join(od, "labels", stem + ".label"))
            total += len(p); kept += int(m.sum())
        print(f"{name}: {kept} of {total} points kept", flush=True)


main()
