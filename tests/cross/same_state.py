"""Exit 0 when two state files hold the same numbers, bit for bit.

Each file has one particle a line (x y z vx vy vz), written with 17 significant
digits, which round-trip exactly; the languages may format them differently."""
import sys


def numbers(path):
    with open(path) as f:
        return [float(token) for token in f.read().split()]


a, b = numbers(sys.argv[1]), numbers(sys.argv[2])
if len(a) != len(b):
    sys.exit(f"{sys.argv[2]}: {len(b)} numbers, {sys.argv[1]}: {len(a)}")
diff = [i for i, (p, q) in enumerate(zip(a, b)) if p != q]
if diff:
    i = diff[0]
    sys.exit(f"{len(diff)} numbers differ; first: value {i} ({a[i]!r} vs {b[i]!r})")
