#!/usr/bin/python3
"""Leave-one-sequence-out evaluation on the SemanticKITTI scans, and the RELLIS-3D half split.

Usage: tests/eval/loso.py [--set key=value ...] [--eval-set key=value ...] [--kitti-only|--rellis-only] [--seeds N]
                          [--kitti DIR --kitti-config FILE] [--rellis-split y|x]
Trains with `terraind train` on four sequences, evaluates with `terraind eval` on the fifth,
for each of the five, and sums the counts; then trains RELLIS-3D on one half of its scan and
evaluates on the other (both ways). Run from the repository root after building.
--seeds N evaluates each trained model with the sampler seeds (mrf.seed) 1..N and prints
each figure's mean [min, max] over them: the annealed labelling depends on the random
stream, and on one RELLIS-3D half a figure moves by several hundredths between seeds.
--kitti DIR takes the five sequences from DIR (e.g. scans thinned by tests/eval/thin_rings.py)
and --kitti-config FILE classifies them with that configuration instead of hdl64e-kitti.yaml;
the --set overrides apply to both training and evaluation, --eval-set ones to evaluation only
(e.g. --eval-set features.intensity_scale=255: held-out scans in other intensity units).
--rellis-split x cuts the RELLIS-3D scan by the plane x = 0 (ahead / behind) instead of y = 0
(left / right), a second split of the one off-road scan.
"""
import json, subprocess, sys, tempfile, os

BIN = "build/daemon/terraind"
D = "../shared/data/semantickitti/sequences"
SEQS = ["00", "01", "03", "04", "10"]
R = "../shared/data/rellis3d-00000"

def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(" ".join(cmd) + "\n" + r.stdout + r.stderr)
    return r.stdout

FIGS = ("F1", "Street P", "Street R", "Rough P", "Rough R", "Obstacle P", "Obstacle R")

def pooled(results):
    """Counts of some eval results summed: point-wise (tp, fp, fn), cell-wise per label (tp, fp, fn, tn)."""
    pw = tuple(sum(j["pw_counts"][k] for j in results) for k in ("tp", "fp", "fn"))
    cw = {l: tuple(sum(j["cellwise"][l][k] for j in results) for k in ("tp", "fp", "fn", "tn"))
          for l in ("Street", "Rough", "Obstacle")}
    return pw, cw

def ratio(a, b):
    return a / max(b, 1)

def pointwise_prf(pw):
    tp, fp, fn = pw
    P = ratio(tp, tp + fp); Rr = ratio(tp, tp + fn)
    return P, Rr, 2 * P * Rr / max(P + Rr, 1e-9)

def figures(results):
    """The pooled figures of some eval results (counts summed), in FIGS order."""
    pw, cw = pooled(results)
    out = [pointwise_prf(pw)[2]]
    for t, f_, n, _ in cw.values():
        out += [ratio(t, t + f_), ratio(t, t + n)]
    return out

def spread(per_seed, title):
    """per_seed: one list of eval results per seed."""
    rows = [figures(r) for r in per_seed]
    line = f"{title} ({len(rows)} seeds, mean [min, max]):"
    for k, name in enumerate(FIGS):
        v = [r[k] for r in rows]
        d = 4 if k == 0 else 3
        line += f" {name} {sum(v) / len(v):.{d}f} [{min(v):.{d}f}, {max(v):.{d}f}] |"
    print(line, flush=True)

def summ(results, title):
    pw, cw = pooled(results)
    P, Rr, F = pointwise_prf(pw)
    line = f"{title}: pw P {P:.4f} R {Rr:.4f} F1 {F:.4f} |"
    for l, (t, f_, n, tn) in cw.items():
        line += f" {l} P {ratio(t, t + f_):.3f} R {ratio(t, t + n):.3f} |"
    print(line, flush=True)
    if os.environ.get("LOSO_RATES"):
        print("  " + " ".join(f"{l} TPR {100 * ratio(t, t + n):.1f}% FPR {100 * ratio(f_, f_ + tn):.1f}%"
                               for l, (t, f_, n, tn) in cw.items()), flush=True)
    return F

def main():
    sets = []
    eval_sets = []
    args = sys.argv[1:]
    mode = "both"
    seeds = 0
    kitti_dir = D
    kitti_cfg = "config/examples/hdl64e-kitti.yaml"
    axis = "y"
    i = 0
    while i < len(args):
        if args[i] == "--set": sets += ["--set", args[i + 1]]; i += 2
        elif args[i] == "--eval-set": eval_sets += ["--set", args[i + 1]]; i += 2
        elif args[i] == "--seeds": seeds = int(args[i + 1]); i += 2
        elif args[i] == "--kitti-only": mode = "kitti"; i += 1
        elif args[i] == "--kitti": kitti_dir = args[i + 1]; i += 2
        elif args[i] == "--kitti-config": kitti_cfg = args[i + 1]; i += 2
        elif args[i] == "--rellis-only": mode = "rellis"; i += 1
        elif args[i] == "--rellis-split":
            if i + 1 >= len(args) or args[i + 1] not in ("x", "y"): sys.exit("--rellis-split takes x or y")
            axis = args[i + 1]; i += 2
        else: sys.exit("unknown argument " + args[i])
    tmp = tempfile.mkdtemp()
    def evaluate(cmd, js):
        """eval once (seeds 0: the configuration's seed), or once per seed 1..seeds."""
        if not seeds:
            run(cmd + ["--json", js] + sets + eval_sets)
            return [json.load(open(js))]
        out = []
        for k in range(1, seeds + 1):
            run(cmd + ["--json", js] + sets + eval_sets + ["--set", f"mrf.seed={k}"])
            out.append(json.load(open(js)))
        return out
    if mode in ("both", "kitti"):
        cfg = kitti_cfg
        per_seed = [[] for _ in range(max(seeds, 1))]  # [0]: the only run without --seeds
        for s in SEQS:
            m = os.path.join(tmp, f"k{s}.yaml"); js = os.path.join(tmp, f"k{s}.json")
            tr = []
            for t in SEQS:
                if t != s: tr += ["--sequence", f"{kitti_dir}/{t}"]
            run([BIN, "train", "--config", cfg, "--label-map", "config/labels/semantickitti.yaml", "--out", m] + tr + sets)
            js_all = evaluate([BIN, "eval", "--config", cfg, "--model", m, "--label-map",
                               "config/labels/semantickitti.yaml", "--sequence", f"{kitti_dir}/{s}"], js)
            for k, j in enumerate(js_all): per_seed[k].append(j)
            if "-v" in os.environ.get("LOSO", ""): summ(js_all[:1], f"  seq {s}")
        if seeds: spread(per_seed, "KITTI LOSO")
        else: summ(per_seed[0], "KITTI LOSO")
    if mode in ("both", "rellis"):
        cfg = "config/examples/rellis-os1.yaml"
        per_seed = [[] for _ in range(max(seeds, 1))]
        for tr_half, ev_half in ((axis + "+", axis + "-"), (axis + "-", axis + "+")):
            m = os.path.join(tmp, f"r{tr_half}.yaml"); js = os.path.join(tmp, f"r{tr_half}.json")
            run([BIN, "train", "--config", cfg, "--label-map", "config/labels/rellis3d.yaml", "--out", m,
                 "--scan", f"{R}/000104.bin", "--labels", f"{R}/000104.label", "--half", tr_half] + sets)
            js_all = evaluate([BIN, "eval", "--config", cfg, "--model", m, "--label-map", "config/labels/rellis3d.yaml",
                               "--scan", f"{R}/000104.bin", "--labels", f"{R}/000104.label", "--half", ev_half], js)
            for k, j in enumerate(js_all): per_seed[k].append(j)
            title = f"RELLIS train {tr_half} eval {ev_half}"
            if seeds: spread([[r] for r in js_all], title)
            else: summ(js_all, title)
        # both folds' counts summed, as the five KITTI folds are
        if seeds: spread(per_seed, "RELLIS both folds")
        else: summ(per_seed[0], "RELLIS both folds")

main()
