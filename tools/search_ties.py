#!/usr/bin/env python3
"""Random search over the later-throw parameters of tools/make_ties.py (the SECOND_THROW sets),
the way its square and granny sets were found (docs/ties.md). Each sample is a whole simulated
tie on data/scenes/instrument-tie-long.json: the first throw, then one later throw with the sampled
set, its tail taken where the simulation puts it. Prints one JSON line per sample: the set, the
knot `lapknot run` reports and whether the thread broke. Run from the repository root after a build:

  python3 tools/search_ties.py --samples 100 [--sense -1] [--around square --spread 0.05] [--jobs 2]
  python3 tools/search_ties.py --double surgeon --spread 0.02 --samples 40
  python3 tools/search_ties.py --after surgeon --around fls-third --spread 0.05 --samples 40

With --double, the sample is the double first throw alone (a DOUBLE_FIRST set of make_ties.py, each
value moved by up to --spread of itself), simulated without later throws: how the surgeon's and
FLS knots' first throw is re-found after a change to the physics.

Without --around, sets are drawn uniformly from RANGES; with it, each value of that SECOND_THROW
set moves by up to --spread of its range. A sample whose poses leave the device workspace is
reported as such and not simulated. Re-check a promising set with the tests' measures (pass-throughs,
peak tension, security pull) before adding it to SECOND_THROW."""
import argparse, concurrent.futures, json, os, random, subprocess, sys, tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_ties as T

SCENE = os.path.join("data", "scenes", "instrument-tie-long.json")
RANGES = {  # name: (low, high); lists are per component
    "ease": (0.0, 0.3), "wrap_along": (0.005, 0.012), "orbit": (0.008, 0.012), "over": (30.0, 280.0),
    "slack": (0.1, 0.5), "open": (0.35, 0.7), "take": (150, 162), "take_dz": (0.0, 0.0015),
    "approach_dz": (0.0, 0.01), "feed": (0.0, 0.5), "back": (0.008, 0.016),
    "wrap_off": ([-0.012, -0.006, 0.018], [0.004, 0.006, 0.03]),
    "pull_left": ([-0.035, -0.008, 0.006], [-0.015, 0.004, 0.016]),
    "pull_right": ([0.04, -0.004, 0.006], [0.062, 0.01, 0.014]),
}

def draw(rng, args):
    p = {}
    base = T.SECOND_THROW[args.around] if args.around else None
    for name, (lo, hi) in RANGES.items():
        if isinstance(lo, list):
            p[name] = [base[name][i] + rng.uniform(-1, 1) * args.spread * (hi[i] - lo[i]) if base else rng.uniform(lo[i], hi[i])
                       for i in range(3)]
        elif name == "take":
            p[name] = base[name] if base else rng.randint(lo, hi)
        else:
            p[name] = base[name] + rng.uniform(-1, 1) * args.spread * (hi - lo) if base else rng.uniform(lo, hi)
    p["sense"] = args.sense if args.sense else (base["sense"] if base else rng.choice([-1, 1]))
    return p

def simulate_tie(p, nodes, after=None):
    # after: a LATER_KNOTS name whose throws (and double first throw) come before the sampled one.
    throws, double_first = [], None
    if after:
        names, *rest = T.LATER_KNOTS[after]
        throws = [T.SECOND_THROW[n] for n in names]
        double_first = rest[2] if len(rest) > 2 else None
    return run_plan(*T.plan_later_throws(SCENE, nodes, throws + [p], double_first=double_first))

def run_plan(left, right):
    """Simulates the two tracks on SCENE: the knot `lapknot run` reports, breakage, physics faults."""
    with tempfile.TemporaryDirectory() as d:
        paths = [os.path.join(d, "left.json"), os.path.join(d, "right.json")]
        T.write(paths[0], left.json("search"))
        T.write(paths[1], right.json("search"))
        run = subprocess.run([T.LAPKNOT, "run", SCENE, "--left", "scripted:" + paths[0], "--right", "scripted:" + paths[1]],
                             capture_output=True, text=True)
    knot = next((line[5:].strip() for line in run.stdout.splitlines() if line.startswith("knot:")), "")
    faults = next((line.split(" physics faults")[0].rsplit(" ", 1)[-1] for line in run.stdout.splitlines() if " physics faults" in line), "?")
    return {"knot": knot, "broke": "breakage" in run.stdout, "physics_faults": faults}

def draw_double(rng, args):
    base = T.DOUBLE_FIRST[args.double]
    return {name: value if name == "stub" else value * (1 + rng.uniform(-1, 1) * args.spread) for name, value in base.items()}

def simulate_double(p, nodes):
    T.DOUBLE_FIRST["search"] = p
    return run_plan(*T.plan_later_throws(SCENE, nodes, [], double_first="search"))

def sample(job):
    index, args = job
    T.__dict__.update(T.LONG_SCENE)
    nodes, _ = T.resample(T.thread_polyline(), T.LINK)
    if args.double:
        p = draw_double(random.Random(args.seed * 100003 + index), args)
        out = {"sample": index, "double": p}
        try:
            out.update(simulate_double(p, nodes))
        except AssertionError as e:
            out["outside_workspace"] = str(e)
        return out
    p = draw(random.Random(args.seed * 100003 + index), args)
    out = {"sample": index, "set": p}
    try:
        out.update(simulate_tie(p, nodes, args.after))
    except AssertionError as e:  # Track.json(): a pose outside the device workspace
        out["outside_workspace"] = str(e)
    except subprocess.CalledProcessError as e:
        out["planning_failed"] = e.stderr.decode(errors="replace")[-300:]
    return out

def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=50)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--sense", type=int, choices=[-1, 1], help="the wrap's sense (default: the base set's, else random)")
    parser.add_argument("--around", choices=sorted(T.SECOND_THROW), help="perturb this SECOND_THROW set instead of drawing from RANGES")
    parser.add_argument("--spread", type=float, default=0.05, help="with --around: the fraction of each range a value may move")
    parser.add_argument("--after", choices=sorted(T.LATER_KNOTS), help="tie this knot's throws first, then the sampled one (the FLS knot's third throw: --after surgeon --around fls-third)")
    parser.add_argument("--double", choices=sorted(T.DOUBLE_FIRST), help="search the double first throw around this DOUBLE_FIRST set")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    if not os.path.exists(T.LAPKNOT):
        sys.exit(f"search_ties.py: {T.LAPKNOT} not found: build first (make build) or set LAPKNOT")
    with concurrent.futures.ProcessPoolExecutor(args.jobs) as pool:
        for out in pool.map(sample, [(i, args) for i in range(args.samples)]):
            print(json.dumps(out), flush=True)

if __name__ == "__main__":
    main()
