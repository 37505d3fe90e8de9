"""Compares two outputs of tests/golden/snap.sh (every file but the binary
recordings and figures; the wall time the main job prints excepted).

Usage: compare.py BEFORE AFTER [--rel TOL] [--allow REGEX]...

Without --rel the files must be equal byte for byte. With --rel TOL a line
may differ in its numbers only (the text between them equal), each number
within TOL relative of the one before (or TOL absolute below 1); every file
whose numbers moved is named with the largest relative change and the line
where it is. --allow REGEX lets lines matching REGEX (in both versions)
differ in any way, and prints them. Exit status 1 when the outputs differ
beyond that."""
import argparse, os, re, sys

p = argparse.ArgumentParser()
p.add_argument("before"); p.add_argument("after")
p.add_argument("--rel", type=float, default=None)
p.add_argument("--allow", action="append", default=[])
args = p.parse_args()
allow = [re.compile(r) for r in args.allow]
NUM = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|NaN|[-+]?inf(?:inity)?", re.I)


def norm(t):
    # The wall time of the main job, the one thing that varies run to run.
    return re.sub(r"\(\d+\.\d s\)", "(T s)", t)


def moved(x, y):
    """The relative change of the numbers of line x to line y, or None when
    their text differs."""
    if NUM.sub("#", x) != NUM.sub("#", y):
        return None
    worst = 0.0
    for u, v in zip(NUM.findall(x), NUM.findall(y)):
        if u == v:
            continue
        try:
            fu, fv = float(u), float(v)
        except ValueError:
            return None
        if fu != fu or fv != fv or abs(fu) == float("inf") or abs(fv) == float("inf"):
            return None
        worst = max(worst, abs(fu - fv) / max(abs(fu), 1.0))
    return worst


bad = 0
for root, _, files in os.walk(args.before):
    for f in sorted(files):
        pa = os.path.join(root, f); rel = os.path.relpath(pa, args.before)
        pb = os.path.join(args.after, rel)
        if f.endswith((".png", ".lvm", ".svg")):
            continue
        if not os.path.exists(pb):
            print("missing", rel); bad += 1; continue
        ta = norm(open(pa, errors="replace").read())
        tb = norm(open(pb, errors="replace").read())
        if ta == tb:
            continue
        la, lb = ta.splitlines(), tb.splitlines()
        if len(la) != len(lb) and args.rel is None:
            print(f"DIFF {rel}: {len(la)} against {len(lb)} lines"); bad += 1; continue
        diffs = [(i, x, y) for i, (x, y) in enumerate(zip(la, lb)) if x != y]
        if len(la) != len(lb):
            print(f"DIFF {rel}: {len(la)} against {len(lb)} lines"); bad += 1
            for i, x, y in diffs[:4]:
                print("   -", x[:200]); print("   +", y[:200])
            continue
        worst, where, hard, allowed = 0.0, None, [], []
        for i, x, y in diffs:
            if any(r.search(x) and r.search(y) for r in allow):
                allowed.append((i, x, y)); continue
            m = moved(x, y) if args.rel is not None else None
            if m is None or m > args.rel:
                hard.append((i, x, y))
            elif m > worst:
                worst, where = m, (i, x, y)
        if hard:
            bad += 1
            print(f"DIFF {rel}: {len(hard)} lines")
            for i, x, y in hard[:4]:
                print("   -", x[:200]); print("   +", y[:200])
        elif where:
            print(f"moved {rel}: largest relative change {worst:.2e} (line {where[0] + 1})")
            print("   -", where[1][:160]); print("   +", where[2][:160])
        for i, x, y in allowed[:3]:
            print(f"allowed {rel}:{i + 1}: {x.strip()[:100]}  ->  {y.strip()[:100]}")
print("files differing:", bad)
sys.exit(1 if bad else 0)
