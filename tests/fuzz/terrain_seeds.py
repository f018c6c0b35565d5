#!/usr/bin/env python3
"""Seeds for fuzz_terrain from real scans: consecutive SemanticKITTI scans cut to what the
fuzz target's 20 m grid and 8 KiB input hold, so that its scan-to-scan registration starts
from a real scene and motion (fuzzed scenes seldom register).

Usage: terrain_seeds.py OUT_DIR KITTI_SEQUENCE_DIR...
One seed per pair of consecutive scans of each sequence. Each seed is two scans of fuzz_terrain records (18 bytes: flags, x, y, z, intensity as
float32, laser), the flags byte 1 (raw floats), plus 2 | 4 on a scan's last record (end of
scan; no motion given: the registration's is used). Per scan, up to 110 polar cells of the
virtual scan (0.5 degrees by 0.5 m, 2.5-10 m out) holding a return 0.5-2 m above the sensor's
ground: the cell's lowest return and its highest in that band.
"""
import math
import os
import struct
import sys

SENSOR_HEIGHT = 1.73
CELLS_PER_SCAN = 110


def read_scan(path):
    data = open(path, "rb").read()
    return [struct.unpack_from("<4f", data, 16 * i) for i in range(len(data) // 16)]


def records(points):
    cells = {}
    for p in points:
        x, y, z, _ = p
        r = math.hypot(x, y)
        if not (2.5 <= r <= 10.0 and abs(x) < 10.0 and abs(y) < 10.0):
            continue
        key = (int((math.atan2(y, x) + math.pi) / math.radians(0.5)), int(r / 0.5))
        cells.setdefault(key, []).append(p)
    chosen = []
    for key in sorted(cells):
        pts = cells[key]
        band = [p for p in pts if -SENSOR_HEIGHT + 0.5 <= p[2] <= -SENSOR_HEIGHT + 2.0]
        if band:
            chosen.append((min(pts, key=lambda p: p[2]), max(band, key=lambda p: p[2])))
    step = max(1, len(chosen) // CELLS_PER_SCAN)
    out = [p for pair in chosen[::step][:CELLS_PER_SCAN] for p in pair]
    recs = []
    for i, (x, y, z, intensity) in enumerate(out):
        flags = 1 | (6 if i == len(out) - 1 else 0)
        recs.append(struct.pack("<B4fB", flags, x, y, z, intensity, i % 64))
    return recs


def main():
    if len(sys.argv) < 3:
        sys.exit("usage: terrain_seeds.py OUT_DIR KITTI_SEQUENCE_DIR...")
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    for seq in sys.argv[2:]:
        velodyne = os.path.join(seq, "velodyne")
        scans = sorted(f for f in os.listdir(velodyne) if f.endswith(".bin"))
        if len(scans) < 2:
            sys.exit(f"terrain_seeds.py: {velodyne}: fewer than two scans")
        name = os.path.basename(os.path.normpath(seq))
        for a, b in zip(scans, scans[1:]):
            body = b"".join(records(read_scan(os.path.join(velodyne, a))) +
                            records(read_scan(os.path.join(velodyne, b))))
            with open(os.path.join(out, f"kitti_{name}_{a[:-4]}_{b[:-4]}"), "wb") as f:
                f.write(body)


if __name__ == "__main__":
    main()
