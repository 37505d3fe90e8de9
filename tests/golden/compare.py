"""Compares two outputs of tests/golden/snap.sh byte for byte (every file
but the binary recordings and figures; the wall time the main job prints
excepted). Usage: compare.py BEFORE AFTER; exit status 1 when they differ."""
import sys, os, re
a, b = sys.argv[1], sys.argv[2]
bad = 0
def norm(t):
    # The wall time of the main job, the one thing that varies run to run.
    return re.sub(r"\(\d+\.\d s\)", "(T s)", t)
for root, _, files in os.walk(a):
    for f in files:
        pa = os.path.join(root, f); rel = os.path.relpath(pa, a); pb = os.path.join(b, rel)
        if f.endswith(('.png', '.lvm', '.svg')) and not f.endswith('.json'):
            continue
        if not os.path.exists(pb):
            print("missing", rel); bad += 1; continue
        ta, tb = open(pa, errors='replace').read(), open(pb, errors='replace').read()
        if norm(ta) != norm(tb):
            bad += 1
            la, lb = ta.splitlines(), tb.splitlines()
            diffs = [(i, x, y) for i, (x, y) in enumerate(zip(la, lb)) if x != y]
            print(f"DIFF {rel}: {len(diffs)} lines (len {len(la)} vs {len(lb)})")
            for i, x, y in diffs[:4]:
                print("   -", x[:200]); print("   +", y[:200])
print("files differing:", bad)
sys.exit(1 if bad else 0)
