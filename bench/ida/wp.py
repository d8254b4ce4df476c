"""Work at equal accuracy, IDA against ours, from both solvers' work-precision data.

Reads the rows `problem | rtol | steps | nre | error` printed by `ida_stiff wp` and `vs_ida wp`
(each problem at rtol = 10^(-q/4), q = 12 ... 38), fits log(work) = a + b log(error) per problem
and solver by least squares (single runs scatter by about +-20 % about the line: the step
sequence is round-off sensitive), and compares the two lines over the range of errors both
reach: the ratio ours/IDA at the ends and the geometric middle of that range. This script owns
only that arithmetic.

Usage: wp.py IDA_ROWS OURS_ROWS [RATIO_NAME]; RATIO_NAME (default "ours/IDA") names the ratio of
the second file's work to the first's in the table.
"""

import math
import sys


def load(path):
    data = {}
    for line in open(path):
        c = [x.strip() for x in line.strip().strip("|").split("|")]
        if len(c) != 5:
            continue
        name, _rtol, steps, nre, error = c
        if float(error) <= 0.0:
            continue
        data.setdefault(name, []).append((math.log(float(error)), math.log(float(steps)),
                                          math.log(float(nre))))
    return data


def fit(points, k):
    n = len(points)
    sx = sum(p[0] for p in points)
    sy = sum(p[k] for p in points)
    sxx = sum(p[0] * p[0] for p in points)
    sxy = sum(p[0] * p[k] for p in points)
    b = (n * sxy - sx * sy) / (n * sxx - sx * sx)
    return (sy - b * sx) / n, b


ida, ours = load(sys.argv[1]), load(sys.argv[2])
ratio_name = sys.argv[3] if len(sys.argv) > 3 else "ours/IDA"
print(f"| problem | errors compared | steps {ratio_name} (low, mid, high error) "
      f"| nre {ratio_name} (low, mid, high) |")
print("|---|---|---|---|")
logs_steps, logs_nre = [], []
for name in ida:
    if name not in ours:
        continue
    lo = max(min(p[0] for p in ida[name]), min(p[0] for p in ours[name]))
    hi = min(max(p[0] for p in ida[name]), max(p[0] for p in ours[name]))
    if lo >= hi:
        continue
    cells = []
    for k, logs in ((1, logs_steps), (2, logs_nre)):
        (ai, bi), (ao, bo) = fit(ida[name], k), fit(ours[name], k)
        ratios = [math.exp((ao + bo * x) - (ai + bi * x)) for x in (lo, 0.5 * (lo + hi), hi)]
        logs.append(math.log(ratios[1]))
        cells.append(", ".join(f"{r:.2f}" for r in ratios))
    print(f"| {name} | {math.exp(lo):.1e} … {math.exp(hi):.1e} | {cells[0]} | {cells[1]} |")
gm = lambda logs: math.exp(sum(logs) / len(logs))
print()
print(f"Geometric mean over the problems at the middle of each range: steps {gm(logs_steps):.2f}, "
      f"residual evaluations {gm(logs_nre):.2f} ({ratio_name}; below 1 means less work "
      "for the same accuracy).")
