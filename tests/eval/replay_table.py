#!/usr/bin/python3
"""Decoded drive commands of replayed SemanticKITTI sequences beside the car's motion.

Usage: tests/eval/replay_table.py [--heading] [SEQ ...]
Per sequence: the route goal (where the car is 20 m along its path from scan 0, in scan 0's
lidar frame, as tests/unit/test_planner_replay_kitti.cpp gives it; with --heading the
configuration's default goal heading:0 instead), `terraind replay --config
config/examples/hdl64e-kitti.yaml --scans .../NN/velodyne --set safety.resume_after_s=0
--set planner.goal=...`, commands.log decoded with tests/tools/decode_can_log.py and
docs/terraind.dbc, and a markdown table: one row per DriveCommand with the Status frame sent with
it, next to the car's speed and heading change over the next 12 m from poses.txt (lidar pose =
Tr^-1 P Tr). Run from the repository root after building `terraind` (or with TERRAIND=its path).
The tables in docs/can.md are its output (test CanDbc.TheReplayTablesOfTheDocsAreTheReplaysOwn).
"""
import json, os, subprocess, sys, tempfile
import numpy as np

BIN = os.environ.get("TERRAIND", "build/daemon/terraind")  # the binary (a test names its own)
D = "../shared/data/semantickitti/sequences"


def lidar_poses(seq_dir):
    tr = None
    for line in open(os.path.join(seq_dir, "calib.txt")):
        if line.startswith("Tr:"):
            tr = np.vstack([np.array(line.split()[1:], float).reshape(3, 4), [0, 0, 0, 1]])
    tr_inv = np.linalg.inv(tr)
    out = []
    for line in open(os.path.join(seq_dir, "poses.txt")):
        p = np.vstack([np.array(line.split(), float).reshape(3, 4), [0, 0, 0, 1]])
        out.append(tr_inv @ p @ tr)
    return out


def motion(poses, i, dist):
    """Heading change (deg, left positive) and end point after driving `dist` m from scan i."""
    inv, d, j = np.linalg.inv(poses[i]), 0.0, i
    while j + 1 < len(poses) and d < dist:
        d += np.linalg.norm(poses[j + 1][:3, 3] - poses[j][:3, 3])
        j += 1
    rel = inv @ poses[j]
    return np.degrees(np.arctan2(rel[1, 0], rel[0, 0])), rel[:3, 3]


def main():
    args = sys.argv[1:]
    heading = "--heading" in args
    seqs = [a for a in args if not a.startswith("--")] or ["00", "01", "03", "04", "10"]
    tmp = tempfile.mkdtemp()
    for s in seqs:
        seq_dir = os.path.join(D, s)
        poses = lidar_poses(seq_dir)
        times = [float(t) for t in open(os.path.join(seq_dir, "times.txt")).read().split()]
        _, end = motion(poses, 0, 20.0)
        goal = "heading:0" if heading else "point:%.1f,%.1f" % (end[0], end[1])
        out = os.path.join(tmp, s)
        r = subprocess.run([BIN, "replay", "--config", "config/examples/hdl64e-kitti.yaml", "--scans",
                            os.path.join(seq_dir, "velodyne"), "--out", out, "--set", "safety.resume_after_s=0",
                            "--set", "planner.goal=" + goal], capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(r.stdout + r.stderr)
        dec = subprocess.run(["/usr/bin/python3", "tests/tools/decode_can_log.py", "docs/terraind.dbc",
                              os.path.join(out, "commands.log")], capture_output=True, text=True, check=True)
        frames = [json.loads(l) for l in dec.stdout.splitlines()]
        status = [f for f in frames if f["frame"] == "Status"]
        drive = [f for f in frames if f["frame"] == "DriveCommand"]
        print(f"#### Sequence {s} (goal {goal})\n")
        print("| scan | t (s) | mode | speed_mps | steering_deg | Status reasons | template | car speed (m/s) | car heading change, next 12 m (deg) |")
        print("|---|---|---|---|---|---|---|---|---|")
        modes = {0: "drive", 1: "stop", 2: "emergency"}
        for k, f in enumerate(drive):
            sg = f["signals"]
            st = status[k]["signals"] if k < len(status) else {}
            ok = f["crc_ok"] and (k >= len(status) or status[k]["crc_ok"])
            if k + 1 < len(poses) and k < 10:
                v = np.linalg.norm(poses[k + 1][:3, 3] - poses[k][:3, 3]) / max(times[k + 1] - times[k], 1e-6)
                h, _ = motion(poses, k, 12.0)
                car = f"{v:.1f} | {h:+.1f}"
            else:
                car = "(shutdown) | "
            print(f"| {k} | {f['t']:.1f} | {modes.get(int(sg['mode']), sg['mode'])}{'' if ok else ' (CRC!)'} | "
                  f"{sg['speed_mps']:.2f} | {sg['steering_deg']:+.2f} | {int(st.get('reasons', -1))} | "
                  f"{int(st.get('template_index', -1))} | {car} |")
        print()


if __name__ == "__main__":
    main()
