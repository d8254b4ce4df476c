"""The frms table of RESULTS.md: per configuration the least of the rounds' median times, and
the ratio IDA / ours.

This script owns only that arithmetic; the rows are printed by ida_frms.c and vs_ida.rs with
the columns solver, N, rtol, steps, nre, nje, nlu, nni, ncfn, netf, peak omega, median, min.
"""

import sys


def load(path):
    best = {}
    for line in open(path):
        c = [x.strip() for x in line.strip().strip("|").split("|")]
        if len(c) < 13:
            continue
        t = float(c[11])
        key = (int(c[1]), c[0])
        if key not in best or t < best[key][1]:
            best[key] = (c, t)
    return best


ida, ours = load(sys.argv[1]), load(sys.argv[2])
print("| N | solver | steps | nre | nje | nlu | netf | peak ω [rad/s] | time us | IDA / this |")
print("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
for n in sorted({key[0] for key in ida}):
    t_ida = ida[(n, "ida")][1]
    rows = [(k, v) for k, v in ida.items() if k[0] == n]
    rows += [(k, v) for k, v in ours.items() if k[0] == n]
    for (_, name), (c, t) in rows:
        print(f"| {n} | {name} | {c[3]} | {c[4]} | {c[5]} | {c[6]} | {c[9]} | {c[10]} | "
              f"{t:.1f} | {t_ida / t:.2f} |")
