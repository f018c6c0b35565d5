#!/usr/bin/python3
"""What the trail prior (tracking.enabled, eq. 6.6-6.7) does to the replayed grids.

Usage: tests/eval/trail_prior.py [SEQ ...]
Replays each SemanticKITTI sequence (default: all five) with `terraind replay --config
config/examples/hdl64e-kitti.yaml --scans .../NN/velodyne`, once with tracking off and once with
the shipped tracking on, scores scans 2-9 (from the third on: a track needs three detections)
with ../shared/tools/score_terrain.py --dataset kitti, and prints the cell-wise Street and Rough
figures of both and their difference. The shipped model is trained on these scans: the figures
compare the two runs, they are not held-out accuracy. Run from the repository root after
building `terraind`.
"""
import json, os, subprocess, sys, tempfile

BIN = "build/daemon/terraind"
D = "../shared/data/semantickitti/sequences"
SCORER = "../shared/tools/score_terrain.py"


def run(seq, out, sets):
    r = subprocess.run([BIN, "replay", "--config", "config/examples/hdl64e-kitti.yaml", "--scans",
                        os.path.join(D, seq, "velodyne"), "--out", out] + sets,
                       capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"replay of {seq} failed:\n{r.stderr}")
    args = []
    for k in range(2, 10):
        n = f"{k:06d}"
        args += [os.path.join(D, seq, "velodyne", n + ".bin"), os.path.join(D, seq, "labels", n + ".label"),
                 os.path.join(out, "points", n + ".u8"), os.path.join(out, "grids", n)]
    s = subprocess.run(["/usr/bin/python3", SCORER, "--dataset", "kitti"] + args, capture_output=True, text=True)
    line = [l for l in s.stdout.splitlines() if l.startswith("RESULT ")]
    if not line:
        sys.exit(f"scorer failed:\n{s.stdout}\n{s.stderr}")
    with open(os.path.join(out, "metrics.json")) as f:
        tracks = json.load(f).get("tracks", {})
    return json.loads(line[0][7:]), tracks


def main():
    seqs = sys.argv[1:] or ["00", "01", "03", "04", "10"]
    tmp = tempfile.mkdtemp()
    keys = ["Street_P", "Street_R", "Rough_P", "Rough_R", "Obstacle_P", "Obstacle_R"]
    print("seq  confirmed | " + " | ".join(f"{k:>10}" for k in keys) + "   (off -> on)")
    for s in seqs:
        off, _ = run(s, os.path.join(tmp, s + "-off"), ["--set", "tracking.enabled=false"])
        on, tracks = run(s, os.path.join(tmp, s + "-on"), [])
        cells = " | ".join(f"{off[k]:.3f}>{on[k]:.3f}" for k in keys)
        print(f"{s}   {tracks.get('confirmed', 0):9d} | {cells}")


if __name__ == "__main__":
    main()
