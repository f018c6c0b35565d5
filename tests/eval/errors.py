#!/usr/bin/python3
"""Where the held-out errors come from: breaks the leave-one-sequence-out (SemanticKITTI) and
half-split (RELLIS-3D) outputs down by cause, with the independent scorer's rules.

Usage: tests/eval/errors.py [--set key=value ...] [--kitti-only|--rellis-only] [--keep DIR]
                            [--rellis-split y|x]
Trains each fold with `terraind train` exactly as tests/eval/loso.py does, classifies every
held-out scan with `terraind classify` (the command the goals are checked with), then, per
scan, bins the points into the classifier's grid cells and counts with the rules of
../shared/tools/score_terrain.py: a cell's truth is the majority of its labelled points (ties
to the lower code), a predicted Obstacle cell holding any Obstacle point is correct.
Prints:
- Obstacle FN cells (majority Obstacle, predicted otherwise) by predicted label, dominant
  class, point count, height of the cell's lowest and highest point above the ground (the
  ground: lowest labelled-ground point of the cell, else the mean over the 7x7 cells around),
  and range;
- Street FP cells (predicted Street, majority Rough or Obstacle) by truth, dominant class,
  point count, range, and the same for Rough FP / Street FN;
- RELLIS-3D y- -> y+ (and y+ -> y-) point-wise ground FN / FP by class and range;
- what widening the predicted Obstacle regions by one cell would buy: per number of
  predicted-Obstacle neighbours and height span of a Street / Rough cell, the cells holding an
  Obstacle point (new true Obstacle cells; misses among them) against those without (new false
  Obstacle cells);
- whether one score per cell picks those cells out instead (candidates(): intensity spread, 3D
  scattering, normal tilt, the highest point around, in front and behind, returns against the
  scan's cells at that range): for each, the Street / Rough cells ranked by it, and the cells
  holding an Obstacle point among the top ones by the time 200, 400 and 800 hold none, against
  what recall 0.97 at precision 0.93 would need.
Run from the repository root after building `terraind` (python3 with numpy: /usr/bin/python3).
"""
import collections, os, subprocess, sys, tempfile
import numpy as np

BIN = "build/daemon/terraind"
D = "../shared/data/semantickitti/sequences"
SEQS = ["00", "01", "03", "04", "10"]
R = "../shared/data/rellis3d-00000"
SETS = {
    "rellis": dict(street={10, 23}, rough={1, 3, 6, 31, 33}, void={0}, ignore_pw={0, 19}),
    "kitti": dict(street={40, 44, 48, 49, 60}, rough={72}, void={0, 1}, ignore_pw={0, 1, 70}),
}
KITTI_NAMES = {10: "car", 11: "bicycle", 13: "bus", 15: "motorcycle", 18: "truck", 20: "other-vehicle",
               30: "person", 31: "bicyclist", 32: "motorcyclist", 40: "road", 44: "parking", 48: "sidewalk",
               49: "other-ground", 50: "building", 51: "fence", 52: "other-structure", 60: "lane-marking",
               70: "vegetation", 71: "trunk", 72: "terrain", 80: "pole", 81: "traffic-sign", 99: "other-object",
               252: "moving-car", 254: "moving-person", 255: "moving-motorcyclist", 258: "moving-truck",
               259: "moving-other-vehicle"}
RELLIS_NAMES = {0: "void", 1: "dirt", 3: "grass", 4: "tree", 5: "pole", 6: "water", 8: "vehicle", 9: "object",
                10: "asphalt", 12: "building", 15: "log", 17: "person", 18: "fence", 19: "bush", 23: "concrete",
                27: "barrier", 31: "puddle", 33: "mud", 34: "rubble"}
LNAME = {0: "Unknown", 1: "Street", 2: "Rough", 3: "Obstacle"}


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(" ".join(cmd) + "\n" + r.stdout + r.stderr)
    return r.stdout


def read_grid(prefix):
    text = open(prefix + ".yaml").read()
    vals = {}
    for line in text.splitlines():
        if ":" in line:
            k, v = line.split(":", 1); vals[k.strip()] = v.strip()
    res = float(vals["resolution"])
    org = [float(x) for x in vals["origin"].strip("[]").split(",")[:2]]
    data = open(prefix + ".pgm", "rb").read()
    parts = data.split(maxsplit=4)
    w, h = int(parts[1]), int(parts[2])
    img = np.frombuffer(parts[4][:w * h], dtype=np.uint8).reshape(h, w)
    return res, org, img


def candidates(pts, key, inimg, img, res, org, count):
    """Per-cell scores (h x w arrays) that might single out the Obstacle cells the classifier
    calls ground, for Cells.flips: higher should mean more Obstacle-like. Every point of the
    grid counts, labelled or not, as the classifier sees them."""
    h, w = img.shape
    C = h * w
    k, x, y, z, it = key[inimg], *(pts[inimg, j].astype(np.float64) for j in range(4))
    n = np.maximum(count, 1)
    zmin = np.full(C, np.inf); np.minimum.at(zmin, k, z)
    zmax = np.full(C, np.nan); np.fmax.at(zmax, k, z)
    mean = lambda v: np.bincount(k, weights=v, minlength=C) / n
    isd = np.sqrt(np.maximum(mean(it * it) - mean(it) ** 2, 0))
    # 3D covariance of the cell's points: scattering (smallest over largest eigenvalue) and the
    # tilt of the normal (the smallest eigenvalue's eigenvector) from the vertical
    xyz = (x, y, z)
    cov = np.zeros((C, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            cov[:, a, b] = cov[:, b, a] = mean(xyz[a] * xyz[b]) - mean(xyz[a]) * mean(xyz[b])
    ev, vec = np.linalg.eigh(cov + 1e-9 * np.eye(3))
    few = count < 3
    scat = np.where(few, np.nan, ev[:, 0] / np.maximum(ev[:, 2], 1e-12))
    tilt = np.where(few, np.nan, 1 - np.abs(vec[:, 2, 0]))
    # the highest point nearby above the cell's lowest: the 8 neighbours, and the cells 0.5-3 m
    # along the ray towards the sensor (a canopy in front) and away from it (a hedge behind)
    rr, cc = np.divmod(np.arange(C), w)
    cx = org[0] + (cc + 0.5) * res; cy = org[1] + (h - 1 - rr + 0.5) * res
    rng = np.maximum(np.hypot(cx, cy), 1e-6)
    def top_at(px, py):
        c2 = np.floor((px - org[0]) / res).astype(np.int64); r2 = h - 1 - np.floor((py - org[1]) / res).astype(np.int64)
        ok = (c2 >= 0) & (c2 < w) & (r2 >= 0) & (r2 < h)
        out = np.full(C, np.nan); out[ok] = zmax[r2[ok] * w + c2[ok]]
        return out
    near = np.full(C, np.nan)
    nobs = np.zeros(C)
    P = np.pad(img.astype(np.int64), 1)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                near = np.fmax(near, top_at(cx + dc * res, cy - dr * res))
                nobs += (P[1 + dr:1 + dr + h, 1 + dc:1 + dc + w] == 3).reshape(-1)
    front = np.full(C, np.nan); behind = np.full(C, np.nan)
    for d in np.arange(0.5, 3.01, 0.5):
        front = np.fmax(front, top_at(cx - cx / rng * d, cy - cy / rng * d))
        behind = np.fmax(behind, top_at(cx + cx / rng * d, cy + cy / rng * d))
    # returns over the median of the scan's non-Obstacle cells at the same range (whole metres)
    rb = np.floor(rng).astype(np.int64)
    ground = (count > 0) & (img.reshape(-1) != 3)
    med = np.full(rb.max() + 1, np.nan)
    for r in np.unique(rb[ground]):
        med[r] = np.median(count[ground & (rb == r)])
    lo = np.where(np.isfinite(zmin), zmin, np.nan)
    out = {"Obstacle neighbours, then span": nobs + np.clip(np.nan_to_num(zmax - lo), 0, 0.99),
           "span": zmax - lo, "intensity sd": isd, "scattering": scat, "normal tilt": tilt,
           "highest neighbour": near - lo, "highest in front": front - lo, "highest behind": behind - lo,
           "returns / range median": count / med[rb]}
    return {k2: v.reshape(h, w) for k2, v in out.items()}


class Cells:
    """Per-cell records of the scored cells of many scans."""

    def __init__(self):
        self.rows = []
        self.scans = 0

    def add_scan(self, scan, label, pred_u8, grid, ds, half=None):
        C = SETS[ds]
        pts = np.fromfile(scan, dtype=np.float32).reshape(-1, 4)
        lab = np.fromfile(label, dtype=np.uint32) & 0xFFFF
        res, org, img = read_grid(grid)
        h, w = img.shape
        valid = np.linalg.norm(pts[:, :3], axis=1) > 0
        col = np.floor((pts[:, 0] - org[0]) / res).astype(np.int64)
        row = h - 1 - np.floor((pts[:, 1] - org[1]) / res).astype(np.int64)
        inimg = valid & (col >= 0) & (col < w) & (row >= 0) & (row < h)
        gt = np.zeros(len(pts), dtype=np.int64)
        gt[np.isin(lab, list(C["street"]))] = 1
        gt[np.isin(lab, list(C["rough"]))] = 2
        gt[~np.isin(lab, list(C["street"] | C["rough"] | C["void"]))] = 3
        # the ground of each cell: lowest labelled-ground point, else the 7x7 mean of those
        gz = np.full((h, w), np.inf)
        g = inimg & (gt > 0) & (gt < 3)
        np.minimum.at(gz, (row[g], col[g]), pts[g, 2])
        have = np.isfinite(gz)
        s = np.where(have, gz, 0.0); n = have.astype(float)
        def box(a, r):
            c = np.cumsum(np.cumsum(np.pad(a, ((r + 1, r), (r + 1, r))), 0), 1)
            return c[2 * r + 1:, 2 * r + 1:] - c[:-2 * r - 1, 2 * r + 1:] - c[2 * r + 1:, :-2 * r - 1] + c[:-2 * r - 1, :-2 * r - 1]
        ground = np.where(have, gz, box(s, 3) / np.maximum(box(n, 3), 1e-9))
        ground[~have & (box(n, 3) == 0)] = np.nan
        region = inimg & (np.abs(pts[:, 0]) <= 30) & (np.abs(pts[:, 1]) <= 30) & ~np.isin(lab, list(C["void"]))
        if half:
            v = pts[:, 0] if half[0] == "x" else pts[:, 1]
            region &= (v >= 0) if half[1] == "+" else (v < 0)
        key = row * w + col
        allcnt = np.bincount(key[inimg], minlength=h * w)
        cand = candidates(pts, key, inimg, img, res, org, allcnt)
        idx = np.nonzero(region)[0]
        order = idx[np.argsort(key[idx], kind="stable")]
        k = key[order]
        starts = np.r_[0, np.nonzero(np.diff(k))[0] + 1]
        for a, b in zip(starts, np.r_[starts[1:], len(k)]):
            sel = order[a:b]
            gg = gt[sel]
            cnt = np.bincount(gg, minlength=4)
            maj = int(cnt[1:].argmax() + 1)
            r_, c_ = row[sel[0]], col[sel[0]]
            p = int(img[r_, c_])
            ob = lab[sel][gg == maj]
            dom = int(np.bincount(ob).argmax())
            zmin, zmax = float(pts[sel, 2].min()), float(pts[sel, 2].max())
            gr = ground[r_, c_]
            x = org[0] + (c_ + 0.5) * res; y = org[1] + (h - 1 - r_ + 0.5) * res
            self.rows.append(dict(maj=maj, pred=p, any_obst=bool(np.any(gg == 3)), dom=dom, n=int(allcnt[key[sel[0]]]),
                                  low=zmin - gr if np.isfinite(gr) else np.nan,
                                  top=zmax - gr if np.isfinite(gr) else np.nan, rng=float(np.hypot(x, y)),
                                  share=float(cnt[maj] / cnt[1:].sum()), scan=self.scans,
                                  cx=int(c_), cy=int(r_), span=zmax - zmin,
                                  cand={k: float(v[r_, c_]) for k, v in cand.items()}))
        self.scans += 1

    def table(self, title, rows, names, key_fns):
        print(f"\n{title}: {len(rows)} cells")
        for kname, fn in key_fns:
            c = collections.Counter(fn(r) for r in rows)
            items = sorted(c.items(), key=lambda kv: -kv[1])
            print(f"  by {kname:13s}: " + ", ".join(f"{k} {v}" for k, v in items[:12]))

    def report(self, names):
        rows = self.rows
        def correct(r):
            return (r["pred"] == 3 and r["any_obst"]) or r["pred"] == r["maj"]
        tot = collections.Counter()
        for r in rows:
            if correct(r): tot[(r["maj"] if r["pred"] != 3 else 3, "tp")] += 1
            else:
                tot[(r["pred"], "fp")] += 1; tot[(r["maj"], "fn")] += 1
        print("cell-wise: " + " | ".join(
            f"{LNAME[l]} P {tot[(l, 'tp')] / max(tot[(l, 'tp')] + tot[(l, 'fp')], 1):.3f} "
            f"R {tot[(l, 'tp')] / max(tot[(l, 'tp')] + tot[(l, 'fn')], 1):.3f} "
            f"(TP {tot[(l, 'tp')]} FP {tot[(l, 'fp')]} FN {tot[(l, 'fn')]})" for l in (1, 2, 3)))
        def nb(r):
            n = r["n"]
            return "1" if n == 1 else "2-4" if n < 5 else "5-9" if n < 10 else "10-29" if n < 30 else "30+"
        def hb(v):
            if v != v: return "no ground"
            for t in (0.1, 0.2, 0.3, 0.5, 1.0, 2.0):
                if v < t: return f"<{t}"
            return ">=2.0"
        def rb(r):
            for t in (5, 10, 15, 20, 30):
                if r["rng"] < t: return f"<{t}m"
            return ">=30m"
        def pb(r):
            s = r["share"]
            return "<0.6" if s < 0.6 else "<0.8" if s < 0.8 else "<1" if s < 1 else "1.0"
        keys = [("predicted", lambda r: LNAME[r["pred"]]), ("dominant", lambda r: names.get(r["dom"], r["dom"])),
                ("points", nb), ("low above gnd", lambda r: hb(r["low"])), ("top above gnd", lambda r: hb(r["top"])),
                ("range", rb), ("purity", pb)]
        fn3 = [r for r in rows if r["maj"] == 3 and r["pred"] != 3]
        self.table("Obstacle FN (majority Obstacle, predicted otherwise)", fn3, names, keys)
        fp1 = [r for r in rows if r["pred"] == 1 and not correct(r)]
        self.table("Street FP (predicted Street, majority Rough / Obstacle)", fp1, names,
                   [("truth", lambda r: LNAME[r["maj"]])] + keys[1:])
        fn1 = [r for r in rows if r["maj"] == 1 and not correct(r)]
        self.table("Street FN (majority Street, predicted otherwise)", fn1, names, keys)
        fp2 = [r for r in rows if r["pred"] == 2 and not correct(r)]
        self.table("Rough FP (predicted Rough, majority Street / Obstacle)", fp2, names,
                   [("truth", lambda r: LNAME[r["maj"]])] + keys[1:])
        fp3 = [r for r in rows if r["pred"] == 3 and not correct(r)]
        self.table("Obstacle FP (predicted Obstacle, no Obstacle point)", fp3, names,
                   [("truth", lambda r: LNAME[r["maj"]])] + keys[1:])
        self.widening(tot)
        self.flips(tot)

    def widening(self, tot):
        """What turning Street / Rough cells beside predicted Obstacle cells into Obstacle would
        buy: per number of predicted-Obstacle neighbours (among the scored cells) and height span
        of the cell (highest minus lowest of its scored points), the cells holding an Obstacle point
        (each a new true Obstacle; of them, those with an Obstacle majority: a miss fewer) and
        those without (each a new false Obstacle)."""
        pred = {(r["scan"], r["cy"], r["cx"]): r["pred"] for r in self.rows}
        spans = (0.05, 0.1, 0.15, 0.25)
        bins = [f"<{t}" for t in spans] + [f">={spans[-1]}"]
        def sb(v):
            return bins[sum(v >= t for t in spans)]
        gain, miss, cost = collections.Counter(), collections.Counter(), collections.Counter()
        for r in self.rows:
            if r["pred"] not in (1, 2): continue
            k = sum(pred.get((r["scan"], r["cy"] + dy, r["cx"] + dx)) == 3
                    for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx)
            key = (min(k, 4), sb(r["span"]))
            if r["any_obst"]:
                gain[key] += 1; miss[key] += r["maj"] == 3
            else: cost[key] += 1
        tp, fp, fn = tot[(3, "tp")], tot[(3, "fp")], tot[(3, "fn")]
        print(f"\nWidening Obstacle by one cell (now Obstacle TP {tp}, FP {fp}, FN {fn}): turning a cell "
              "raises TP by one if it holds an Obstacle point (and lowers FN if their majority), else FP")
        print("  Obstacle neighbours, span: cells with an Obstacle point (misses among them) / without")
        for k in range(5):
            print(f"  {k}{'+' if k == 4 else ' '}: " + ", ".join(
                f"{sb_}: {gain[(k, sb_)]} ({miss[(k, sb_)]}) / {cost[(k, sb_)]}"
                for sb_ in bins))


    def flips(self, tot):
        """Whether any of the candidates() scores picks out the cells to turn into Obstacle:
        the Street / Rough cells ranked by each score, and how many of the top ones hold an
        Obstacle point (misses among them) by the time 200, 400 and 800 of them hold none."""
        tp, fp, fn = tot[(3, "tp")], tot[(3, "fp")], tot[(3, "fn")]
        need = fn - int(0.03 * (tp + fn))
        # precision stays 0.93 while (tp + g) / (tp + fp + g + c) >= 0.93 for g new true cells
        afford = int((tp + need - 0.93 * (tp + fp + need)) / 0.93)
        print(f"\nTurning Street / Rough cells into Obstacle, ranked by one score each: recall 0.97 needs "
              f"{need} misses found, and precision 0.93 then allows {afford} new false Obstacle cells")
        pool = [r for r in self.rows if r["pred"] in (1, 2)]
        gain = np.array([r["any_obst"] for r in pool]); miss = np.array([r["maj"] == 3 for r in pool])
        for name in pool[0]["cand"]:
            v = np.array([r["cand"][name] for r in pool])
            o = np.argsort(-np.where(np.isfinite(v), v, -np.inf), kind="stable")
            g, m, c = np.cumsum(gain[o]), np.cumsum(miss[o]), np.cumsum(~gain[o])
            at = [min(int(np.searchsorted(c, cost)), len(c) - 1) for cost in (200, 400, 800)]
            print(f"  {name:32s}: " + ", ".join(f"{g[i]} ({m[i]}) for {cost}" for i, cost in zip(at, (200, 400, 800))))


def pointwise(scan, label, pred_u8, ds, half, names):
    """Point-wise ground FN / FP inside the 40x40 m square by class and range."""
    C = SETS[ds]
    pts = np.fromfile(scan, dtype=np.float32).reshape(-1, 4)
    lab = np.fromfile(label, dtype=np.uint32) & 0xFFFF
    pred = np.fromfile(pred_u8, dtype=np.uint8)
    valid = np.linalg.norm(pts[:, :3], axis=1) > 0
    box = valid & (np.abs(pts[:, 0]) <= 20) & (np.abs(pts[:, 1]) <= 20) & ~np.isin(lab, list(C["ignore_pw"]))
    if half:
        v = pts[:, 0] if half[0] == "x" else pts[:, 1]
        box &= (v >= 0) if half[1] == "+" else (v < 0)
    gt_g = np.isin(lab, list(C["street"] | C["rough"])); pr_g = np.isin(pred, [1, 2])
    rng = np.hypot(pts[:, 0], pts[:, 1])
    rb = np.digitize(rng, [5, 10, 15, 20])
    rlab = ["<5", "5-10", "10-15", "15-20", ">=20"]
    for name, m in (("FN (ground predicted non-ground)", box & gt_g & ~pr_g), ("FP (non-ground predicted ground)", box & ~gt_g & pr_g)):
        cls = collections.Counter(names.get(int(c), int(c)) for c in lab[m])
        rr = collections.Counter(rlab[int(b)] for b in rb[m])
        pl = collections.Counter(LNAME[int(p)] for p in pred[m])
        print(f"  {name}: {int(m.sum())} points; by class {dict(cls.most_common(8))}; by range {dict(rr)}; predicted {dict(pl)}")
    tp = int((box & gt_g & pr_g).sum()); fp = int((box & ~gt_g & pr_g).sum()); fn = int((box & gt_g & ~pr_g).sum())
    P = tp / max(tp + fp, 1); Rr = tp / max(tp + fn, 1)
    print(f"  point-wise P {P:.4f} R {Rr:.4f} F1 {2 * P * Rr / max(P + Rr, 1e-9):.4f}")


def main():
    args = sys.argv[1:]
    sets, mode, keep, axis = [], "both", None, "y"
    i = 0
    while i < len(args):
        if args[i] == "--set": sets += ["--set", args[i + 1]]; i += 2
        elif args[i] == "--kitti-only": mode = "kitti"; i += 1
        elif args[i] == "--rellis-only": mode = "rellis"; i += 1
        elif args[i] == "--keep": keep = args[i + 1]; i += 2
        elif args[i] == "--rellis-split":  # as tests/eval/loso.py: x cuts ahead / behind
            if i + 1 >= len(args) or args[i + 1] not in ("x", "y"): sys.exit("--rellis-split takes x or y")
            axis = args[i + 1]; i += 2
        else: sys.exit("unknown argument " + args[i])
    tmp = keep or tempfile.mkdtemp()
    os.makedirs(tmp, exist_ok=True)
    if mode in ("both", "kitti"):
        cfg = "config/examples/hdl64e-kitti.yaml"
        cells = Cells()
        for s in SEQS:
            m = os.path.join(tmp, f"k{s}.yaml")
            tr = []
            for t in SEQS:
                if t != s: tr += ["--sequence", f"{D}/{t}"]
            run([BIN, "train", "--config", cfg, "--label-map", "config/labels/semantickitti.yaml", "--out", m] + tr + sets)
            for f in sorted(os.listdir(f"{D}/{s}/velodyne")):
                stem = f[:-4]
                scan = f"{D}/{s}/velodyne/{f}"; label = f"{D}/{s}/labels/{stem}.label"
                out = os.path.join(tmp, f"k{s}_{stem}")
                run([BIN, "classify", "--config", cfg, "--model", m, "--in", scan, "--points-out", out + ".u8",
                     "--grid-out", out] + sets)
                cells.add_scan(scan, label, out + ".u8", out, "kitti")
        print("== SemanticKITTI leave-one-sequence-out ==")
        cells.report(KITTI_NAMES)
    if mode in ("both", "rellis"):
        cfg = "config/examples/rellis-os1.yaml"
        for tr_half, ev_half in ((axis + "-", axis + "+"), (axis + "+", axis + "-")):
            m = os.path.join(tmp, f"r{tr_half}.yaml")
            run([BIN, "train", "--config", cfg, "--label-map", "config/labels/rellis3d.yaml", "--out", m,
                 "--scan", f"{R}/000104.bin", "--labels", f"{R}/000104.label", "--half", tr_half] + sets)
            out = os.path.join(tmp, f"r{tr_half}")
            run([BIN, "classify", "--config", cfg, "--model", m, "--in", f"{R}/000104.bin", "--points-out",
                 out + ".u8", "--grid-out", out] + sets)
            print(f"\n== RELLIS-3D train {tr_half} eval {ev_half} ==")
            pointwise(f"{R}/000104.bin", f"{R}/000104.label", out + ".u8", "rellis", ev_half, RELLIS_NAMES)
            cells = Cells()
            cells.add_scan(f"{R}/000104.bin", f"{R}/000104.label", out + ".u8", out, "rellis", ev_half)
            cells.report(RELLIS_NAMES)


main()
