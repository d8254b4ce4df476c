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
        if c[0] not in best or t < best[c[0]][1]:
            best[c[0]] = (c, t)
    return best


ida, ours = load(sys.argv[1]), load(sys.argv[2])
t_ida = ida["ida"][1]
print("| solver | steps | nre | nje | nlu | netf | peak ω [rad/s] | time us | IDA / this |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
for name, (c, t) in list(ida.items()) + list(ours.items()):
    print(f"| {name} | {c[3]} | {c[4]} | {c[5]} | {c[6]} | {c[9]} | {c[10]} | {t:.1f} | "
          f"{t_ida / t:.2f} |")
