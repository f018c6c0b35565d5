#!/usr/bin/python3
"""Leave-one-sequence-out evaluation on the SemanticKITTI scans, and the RELLIS-3D half split.

Usage: tests/eval/loso.py [--set key=value ...] [--kitti-only|--rellis-only] [--seeds N]
Trains with `terraind train` on four sequences, evaluates with `terraind eval` on the fifth,
for each of the five, and sums the counts; then trains RELLIS-3D on one half of its scan and
evaluates on the other (both ways). Run from the repository root after building.
--seeds N evaluates each trained model with the sampler seeds (mrf.seed) 1..N and prints
each figure's mean [min, max] over them: the annealed labelling depends on the random
stream, and on one RELLIS-3D half a figure moves by several hundredths between seeds.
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

def figures(results):
    """The pooled figures of some eval results (counts summed), in FIGS order."""
    tp = sum(j["pw_counts"]["tp"] for j in results); fp = sum(j["pw_counts"]["fp"] for j in results)
    fn = sum(j["pw_counts"]["fn"] for j in results)
    P = tp / max(tp + fp, 1); Rr = tp / max(tp + fn, 1); out = [2 * P * Rr / max(P + Rr, 1e-9)]
    for l in ("Street", "Rough", "Obstacle"):
        t = sum(j["cellwise"][l]["tp"] for j in results); f_ = sum(j["cellwise"][l]["fp"] for j in results)
        n = sum(j["cellwise"][l]["fn"] for j in results)
        out += [t / max(t + f_, 1), t / max(t + n, 1)]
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
    tot = {"pw": [0, 0, 0]}
    cw = {l: [0, 0, 0, 0] for l in ("Street", "Rough", "Obstacle")}
    for j in results:
        c = j["pw_counts"]; tot["pw"] = [tot["pw"][0] + c["tp"], tot["pw"][1] + c["fp"], tot["pw"][2] + c["fn"]]
        for l in cw:
            x = j["cellwise"][l]; cw[l] = [cw[l][0] + x["tp"], cw[l][1] + x["fp"], cw[l][2] + x["fn"], cw[l][3] + x["tn"]]
    tp, fp, fn = tot["pw"]
    P = tp / max(tp + fp, 1); Rr = tp / max(tp + fn, 1); F = 2 * P * Rr / max(P + Rr, 1e-9)
    line = f"{title}: pw P {P:.4f} R {Rr:.4f} F1 {F:.4f} |"
    for l, (t, f_, n, tn) in cw.items():
        line += f" {l} P {t / max(t + f_, 1):.3f} R {t / max(t + n, 1):.3f} |"
    print(line, flush=True)
    if os.environ.get("LOSO_RATES"):
        print("  " + " ".join(f"{l} TPR {100 * t / max(t + n, 1):.1f}% FPR {100 * f_ / max(f_ + tn, 1):.1f}%"
                               for l, (t, f_, n, tn) in cw.items()), flush=True)
    return F

def main():
    sets = []
    args = sys.argv[1:]
    mode = "both"
    seeds = 0
    i = 0
    while i < len(args):
        if args[i] == "--set": sets += ["--set", args[i + 1]]; i += 2
        elif args[i] == "--seeds": seeds = int(args[i + 1]); i += 2
        elif args[i] == "--kitti-only": mode = "kitti"; i += 1
        elif args[i] == "--rellis-only": mode = "rellis"; i += 1
        else: sys.exit("unknown argument " + args[i])
    tmp = tempfile.mkdtemp()
    def evaluate(cmd, js):
        """eval once (seeds 0: the configuration's seed), or once per seed 1..seeds."""
        if not seeds:
            run(cmd + ["--json", js] + sets)
            return [json.load(open(js))]
        out = []
        for k in range(1, seeds + 1):
            run(cmd + ["--json", js] + sets + ["--set", f"mrf.seed={k}"])
            out.append(json.load(open(js)))
        return out
    if mode in ("both", "kitti"):
        cfg = "config/examples/hdl64e-kitti.yaml"
        res = []; per_seed = [[] for _ in range(max(seeds, 1))]
        for s in SEQS:
            m = os.path.join(tmp, f"k{s}.yaml"); js = os.path.join(tmp, f"k{s}.json")
            tr = []
            for t in SEQS:
                if t != s: tr += ["--sequence", f"{D}/{t}"]
            run([BIN, "train", "--config", cfg, "--label-map", "config/labels/semantickitti.yaml", "--out", m] + tr + sets)
            js_all = evaluate([BIN, "eval", "--config", cfg, "--model", m, "--label-map",
                               "config/labels/semantickitti.yaml", "--sequence", f"{D}/{s}"], js)
            for k, j in enumerate(js_all): per_seed[k].append(j)
            j = js_all[0]; res.append(j)
            if "-v" in os.environ.get("LOSO", ""): summ([j], f"  seq {s}")
        if seeds: spread(per_seed, "KITTI LOSO")
        else: summ(res, "KITTI LOSO")
    if mode in ("both", "rellis"):
        cfg = "config/examples/rellis-os1.yaml"
        res = []; per_seed = [[] for _ in range(max(seeds, 1))]
        for tr_half, ev_half in (("y+", "y-"), ("y-", "y+")):
            m = os.path.join(tmp, f"r{tr_half}.yaml"); js = os.path.join(tmp, f"r{tr_half}.json")
            run([BIN, "train", "--config", cfg, "--label-map", "config/labels/rellis3d.yaml", "--out", m,
                 "--scan", f"{R}/000104.bin", "--labels", f"{R}/000104.label", "--half", tr_half] + sets)
            js_all = evaluate([BIN, "eval", "--config", cfg, "--model", m, "--label-map", "config/labels/rellis3d.yaml",
                               "--scan", f"{R}/000104.bin", "--labels", f"{R}/000104.label", "--half", ev_half], js)
            for k, j in enumerate(js_all): per_seed[k].append(j)
            title = f"RELLIS train {tr_half} eval {ev_half}"
            if seeds: spread([[r] for r in js_all], title)
            else: summ(js_all, title)
            res.append(js_all[0])
        # both folds' counts summed, as the five KITTI folds are
        if seeds: spread(per_seed, "RELLIS both folds")
        else: summ(res, "RELLIS both folds")

main()
