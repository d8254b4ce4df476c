"""Compares `ida_frms check` (C) against `vs_ida frms-check` (Rust): the same lines, values
within a relative 1e-13 of the larger magnitude (or 1e-13 absolute of the row's scale).

This script owns only the comparison; the states and the output format are the programs'.
"""

import sys


def load(path):
    out = {}
    with open(path) as f:
        for line in f:
            *key, value = line.split()
            out[tuple(key)] = float(value)
    return out


c, rust = load(sys.argv[1]), load(sys.argv[2])
assert c.keys() == rust.keys(), "the two programs print different entries"
worst, worst_key, exact = 0.0, None, 0
for key, a in c.items():
    b = rust[key]
    exact += a == b
    diff = abs(a - b) / max(abs(a), abs(b), 1e-300) if a != b else 0.0
    if diff > worst:
        worst, worst_key = diff, key
kinds = {k[0] for k in c}
print(f"{len(c)} values ({', '.join(sorted(kinds))}): {exact} bit-identical, largest relative "
      f"difference {worst:.2e}" + (f" at {' '.join(worst_key)}" if worst_key else ""))
sys.exit(0 if worst <= 1e-13 else 1)
