#!/usr/bin/python3
"""How far the per-cell features can go on the SemanticKITTI scans, whatever the model.

Usage: tests/eval/ceiling.py [--k K] [--train-cells N] [--context] [--set key=value ...]
Dumps every labelled cell of the 50 scans with `terraind train --dump` (the configuration
config/examples/hdl64e-kitti.yaml: its grid, ground and features), then classifies each cell
of one sequence from the cells of the other four (leave one sequence out), by its features
alone (no neighbourhood term, no cell rules), three ways:
- one diagonal Gaussian per label and feature (the thesis' model, eq. 4.4);
- the K nearest training cells (25; N = 20,000 training cells drawn per fold) over the
  shipped feature set, standardised: a classifier that assumes no shape of the densities;
- the same over every feature kind the classifier computes, plus log point count and range.
--context adds a fourth: that feature set plus the highest top height within 2, 4 and 7 cells
and the mean top height within 4 cells (a canopy, hedge or wall nearby).
Prints cell-wise precision / recall per label. A cell's truth is the majority of its labelled
points, as in training; the thesis' Obstacle rule (any Obstacle point) is not applied here,
so the figures sit below the scorer's. If the nearest-neighbour classifier, which can follow
any boundary between the labels in feature space, finds the Obstacle cells no better than the
Gaussians, the misses lie where the features of Obstacle and ground cells coincide.
Run from the repository root after building `terraind` (python3 with numpy: /usr/bin/python3).
"""
import os, subprocess, sys, tempfile
import numpy as np

BIN = "build/daemon/terraind"
D = "../shared/data/semantickitti/sequences"
SEQS = ["00", "01", "03", "04", "10"]
CFG = "config/examples/hdl64e-kitti.yaml"
CELL_M = 0.51282  # the configuration's grid.cell_m
ALL_KINDS = ["roughness", "height_difference", "ground_height", "intensity", "top_height", "local_relief",
             "area_intensity", "area_relief", "scanline_roughness", "area_scanline", "area_top", "ring_slope"]


def shipped_set():
    """The `features.set` list of the configuration (flow style, possibly over several lines)."""
    text = open(CFG).read()
    a = text.index("set:", text.index("\nfeatures:"))
    body = text[text.index("[", a) + 1:text.index("]", a)]
    return [w.strip() for w in body.replace("\n", " ").split(",") if w.strip()]


def gaussian(X, lab, seq):
    pred = np.zeros(len(X), dtype=np.int64)
    for s in range(len(SEQS)):
        tr, te = seq != s, seq == s
        energy = []
        for c in (1, 2, 3):
            m = tr & (lab == c)
            mu, sd = X[m].mean(0), X[m].std(0) + 1e-6
            energy.append((0.5 * ((X[te] - mu) / sd) ** 2 + np.log(sd)).sum(1))
        pred[te] = np.argmin(np.stack(energy, 1), 1) + 1
    return pred


def nearest(X, lab, seq, k, ntrain):
    pred = np.zeros(len(X), dtype=np.int64)
    rng = np.random.default_rng(1)
    for s in range(len(SEQS)):
        tr = np.nonzero(seq != s)[0]
        te = np.nonzero(seq == s)[0]
        tr = rng.choice(tr, min(ntrain, len(tr)), replace=False)
        mu, sd = X[tr].mean(0), X[tr].std(0) + 1e-9
        A = ((X[tr] - mu) / sd).astype(np.float32)
        B = ((X[te] - mu) / sd).astype(np.float32)
        a2 = (A * A).sum(1)
        ltr = lab[tr]
        for i in range(0, len(te), 500):
            b = B[i:i + 500]
            dist = a2[None, :] - 2.0 * b @ A.T  # |b|^2 is the same for every candidate
            idx = np.argpartition(dist, k, axis=1)[:, :k]
            votes = np.stack([(ltr[idx] == c).sum(1) for c in (1, 2, 3)], 1)
            pred[te[i:i + 500]] = votes.argmax(1) + 1
    return pred


def context(d):
    """Per cell: the highest top height of the cells within 2, 4, 7 cells and the mean within 4
    (metres above the cell's ground, from the dump's log feature), as log(0.05 m + x)."""
    cell = float(CELL_M)
    top = np.exp(d["top_height"]) - 0.05
    # cell centres lie on a lattice of step cell (offset by half a cell for an even count):
    # twice x / cell is an integer of one parity, neighbours 2 apart
    ix = np.round(2.0 * d["x_m"] / cell).astype(np.int64) // 2
    iy = np.round(2.0 * d["y_m"] / cell).astype(np.int64) // 2
    out = np.zeros((len(d), 4))
    for s in np.unique(d["scan"]):
        m = np.nonzero(d["scan"] == s)[0]
        x0, y0 = ix[m].min(), iy[m].min()
        n = max(ix[m].max() - x0, iy[m].max() - y0) + 1
        for j, (r, how) in enumerate(((2, "max"), (4, "max"), (7, "max"), (4, "mean"))):
            g = np.full((n + 2 * r, n + 2 * r), np.nan)
            g[ix[m] - x0 + r, iy[m] - y0 + r] = top[m]
            win = np.stack([g[r + dx:r + dx + n, r + dy:r + dy + n]
                            for dx in range(-r, r + 1) for dy in range(-r, r + 1)])
            ok = ~np.isnan(win)
            if how == "max": v = np.where(ok, win, -np.inf).max(0)
            else: v = np.where(ok, win, 0).sum(0) / np.maximum(ok.sum(0), 1)
            out[m, j] = v[ix[m] - x0, iy[m] - y0]  # the cell itself has data: never empty
    return np.log(0.05 + np.maximum(out, 0))


def report(name, pred, lab):
    parts = []
    for c, n in ((1, "Street"), (2, "Rough"), (3, "Obstacle")):
        tp = np.sum((pred == c) & (lab == c))
        parts.append(f"{n} {tp / max(np.sum(pred == c), 1):.3f} / {tp / max(np.sum(lab == c), 1):.3f}")
    print(f"| {name} | " + " | ".join(parts) + " |", flush=True)


def main():
    args, sets, k, ntrain, ctx = sys.argv[1:], [], 25, 20000, False
    i = 0
    while i < len(args):
        if args[i] == "--set" and i + 1 < len(args): sets += ["--set", args[i + 1]]; i += 2
        elif args[i] == "--k" and i + 1 < len(args): k = int(args[i + 1]); i += 2
        elif args[i] == "--train-cells" and i + 1 < len(args): ntrain = int(args[i + 1]); i += 2
        elif args[i] == "--context": ctx = True; i += 1
        else: sys.exit("unknown argument " + args[i])
    tmp = tempfile.mkdtemp()
    dump = os.path.join(tmp, "cells.csv")
    cmd = [BIN, "train", "--config", CFG, "--label-map", "config/labels/semantickitti.yaml",
           "--out", os.path.join(tmp, "model.yaml"), "--dump", dump] + sets
    for s in SEQS: cmd += ["--sequence", f"{D}/{s}"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0: sys.exit(" ".join(cmd) + "\n" + r.stdout + r.stderr)
    d = np.genfromtxt(dump, delimiter=",", names=True)
    # the scans are dumped in the order given: ten per sequence
    seq = np.repeat(np.arange(len(SEQS)), 10)[d["scan"].astype(int)]
    lab = d["label"].astype(int)
    ship = shipped_set()
    print(f"{len(d)} labelled cells; features {', '.join(ship)}")
    print("| per-cell classifier (leave one sequence out) | Street P / R | Rough P / R | Obstacle P / R |")
    print("|---|---|---|---|")
    Xs = np.stack([d[n] for n in ship], 1)
    report("one Gaussian per label, shipped set", gaussian(Xs, lab, seq), lab)
    report(f"{k} nearest cells, shipped set", nearest(Xs, lab, seq, k, ntrain), lab)
    Xa = np.c_[np.stack([d[n] for n in ALL_KINDS], 1), np.log(d["points"]), d["range_m"] / 10.0]
    report(f"{k} nearest cells, every feature kind + points + range", nearest(Xa, lab, seq, k, ntrain), lab)
    if ctx:
        report(f"{k} nearest cells, the same + tops within 2 / 4 / 7 cells", nearest(np.c_[Xa, context(d)], lab, seq, k, ntrain), lab)


main()
