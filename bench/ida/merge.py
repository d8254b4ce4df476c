"""Merges the tables of ida_stiff.c and runtime/examples/vs_ida.rs into RESULTS.md's body.

This script owns only the joining and the summary arithmetic; both programs print Markdown
rows whose columns are fixed in their sources. The published counts are those of
docs/reference-counts.md (steps, nre, nje, nlu, netf), used to check that the
C transcription reproduces them.
"""

import math
import sys

PUBLISHED = {
    ("rober", 1e-4): (282, 416, 54, 54, 8),
    ("rober", 1e-6): (689, 936, 64, 64, 14),
    ("rober", 1e-8): (1205, 1522, 77, 77, 17),
    ("rober_dae", 1e-4): (282, 416, 54, 54, 8),
    ("rober_dae", 1e-6): (710, 979, 66, 66, 11),
    ("rober_dae", 1e-8): (1031, 1235, 85, 85, 17),
    ("rober_long", 1e-4): (509, 716, 77, 77, 13),
    ("rober_long", 1e-6): (1187, 1563, 91, 91, 21),
    ("rober_long", 1e-8): (2181, 2665, 145, 145, 41),
    ("rober_dae_long", 1e-4): (509, 715, 77, 77, 13),
    ("rober_dae_long", 1e-6): (1126, 1455, 101, 101, 17),
    ("rober_dae_long", 1e-8): (1956, 2302, 154, 154, 38),
    ("vdpol", 1e-4): (766, 1271, 122, 122, 22),
    ("vdpol", 1e-6): (1234, 2166, 120, 120, 35),
    ("vdpol", 1e-8): (2903, 4054, 172, 172, 51),
    ("hires", 1e-4): (274, 441, 39, 39, 6),
    ("hires", 1e-6): (509, 802, 49, 49, 14),
    ("hires", 1e-8): (956, 1292, 74, 74, 18),
}


def rows(path):
    """The data rows of a Markdown table as lists of stripped cells."""
    out = []
    with open(path) as f:
        for line in f:
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) < 3 or cells[0] in ("problem",) or cells[0].startswith("---"):
                continue
            out.append(cells)
    return out


def keep(table, key, new):
    """Adds a round's row; the counts must agree between rounds (both solvers are
    deterministic), the time kept is the least median."""
    old = table.get(key)
    if old is None:
        table[key] = new
        return
    assert old["steps"] == new["steps"], f"{key}: steps differ between rounds"
    old["t"] = min(old["t"], new["t"])
    old["tmin"] = min(old["tmin"], new["tmin"])


def main():
    ida_path, ours_path, reps, rounds = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
    ida = {}
    # Each file holds several rounds; a run's time is the least of its per-round medians.
    for c in rows(ida_path):
        # problem rtol steps nre nje nlu nni ncfn netf error median min
        key = (c[0], float(c[1]))
        new = dict(
            steps=int(c[2]), nre=int(c[3]), nje=int(c[4]), nlu=int(c[5]), netf=int(c[8]),
            error=float(c[9]), t=float(c[10]), tmin=float(c[11]),
        )
        keep(ida, key, new)
    ours = {}
    for c in rows(ours_path):
        # problem rtol solver steps nre nje nlu nni ncfn netf error median min
        key = (c[0], float(c[1]), c[2])
        new = dict(
            steps=int(c[3]), nre=int(c[4]), nje=int(c[5]), nlu=int(c[6]), netf=int(c[9]),
            error=float(c[10]), t=float(c[11]), tmin=float(c[12]),
        )
        keep(ours, key, new)

    print("## IDA's counts against the published table")
    print()
    print("`ida_stiff.c` (IDA defaults, `IDASetStopTime(t_end)`) against")
    print("`docs/reference-counts.md`: steps/nre/nje/nlu/netf.")
    print()
    print("| problem | rtol | this machine | published | same |")
    print("|---|---:|---|---|---|")
    exact = 0
    for key, pub in PUBLISHED.items():
        r = ida[key]
        mine = (r["steps"], r["nre"], r["nje"], r["nlu"], r["netf"])
        same = mine == pub
        exact += same
        print(f"| {key[0]} | {key[1]:.0e} | {'/'.join(map(str, mine))} | "
              f"{'/'.join(map(str, pub))} | {'yes' if same else 'no'} |")
    print()
    print(f"{exact} of {len(PUBLISHED)} runs reproduce the published counts exactly.")
    print()

    print(f"## Wall-clock time (microseconds)")
    print()
    print(f"Each program ran {rounds} times, alternating IDA and ours, each time taking the")
    print(f"median of {reps} complete solves per run; the table keeps the least of the {rounds}")
    print("medians, which discounts the load of the shared machine.")
    print()
    print("ratio = IDA time / our time (above 1: we are faster). κ = 1 is IDA's formulas and")
    print("tolerance semantics (`formula: Bdf`, `tolerance_fraction: 1.0`), κ = 0.5 our defaults")
    print("(`Ndf`, 0.5); both with y'(0) given and the initial-value computation off, as IDA runs")
    print("here. err = the Test Set mixed error at t_end.")
    print()
    print("| problem | rtol | IDA us | ours κ=1 us | ratio | IDA steps/nre | ours κ=1 steps/nre "
          "| IDA err | ours κ=1 err | ours κ=0.5 us | ratio | κ=0.5 steps/nre | κ=0.5 err "
          "| ours κ=1 +IC us |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    ratios1, ratios05, per_step_ida, per_step_ours = [], [], [], []
    for key, r in ida.items():
        a = ours[(key[0], key[1], "ours k=1")]
        b = ours[(key[0], key[1], "ours k=0.5")]
        c = ours[(key[0], key[1], "ours k=1 +IC")]
        q1, q05 = r["t"] / a["t"], r["t"] / b["t"]
        ratios1.append(q1)
        ratios05.append(q05)
        per_step_ida.append(r["t"] / r["steps"])
        per_step_ours.append(a["t"] / a["steps"])
        print(f"| {key[0]} | {key[1]:.0e} | {r['t']:.1f} | {a['t']:.1f} | {q1:.2f} | "
              f"{r['steps']}/{r['nre']} | {a['steps']}/{a['nre']} | {r['error']:.2e} | "
              f"{a['error']:.2e} | {b['t']:.1f} | {q05:.2f} | {b['steps']}/{b['nre']} | "
              f"{b['error']:.2e} | {c['t']:.1f} |")
    print()

    def geo(v):
        return math.exp(sum(math.log(x) for x in v) / len(v))

    print("## Summary")
    print()
    print(f"- IDA / ours (BDF, κ = 1): geometric mean {geo(ratios1):.2f}, range "
          f"{min(ratios1):.2f} to {max(ratios1):.2f} over {len(ratios1)} runs.")
    print(f"- IDA / ours (defaults: NDF, κ = 0.5): geometric mean {geo(ratios05):.2f}, range "
          f"{min(ratios05):.2f} to {max(ratios05):.2f}.")
    print(f"- Time per step: IDA {geo(per_step_ida):.2f} us, ours (BDF, κ = 1) "
          f"{geo(per_step_ours):.2f} us (geometric means).")


main()
