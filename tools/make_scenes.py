#!/usr/bin/env python3
"""Writes the bundled scenes whose shapes are computed: data/scenes/overhand-tighten.json (an
overhand knot: a trefoil cut open at its outermost point, tails along the tangent there, in 3-0
nylon, both ends pulled apart) and data/scenes/catenary.json (a thread hung between two pins,
started on a parabola of its own length). Run from the repository root."""
import json, math, os, sys

def point(t, s):
    return [s * (math.sin(t) + 2 * math.sin(2 * t)), s * (math.cos(t) - 2 * math.cos(2 * t)), s * -math.sin(3 * t)]

def tangent(t):
    v = [math.cos(t) + 4 * math.cos(2 * t), -math.sin(t) + 4 * math.sin(2 * t), -3 * math.cos(3 * t)]
    n = math.sqrt(sum(c * c for c in v))
    return [c / n for c in v]

scale, tail, gap, samples = 0.005, 0.03, 0.25, 240
t0, t1 = math.pi / 3 + gap, math.pi / 3 + 2 * math.pi - gap
a, ta, b, tb = point(t0, scale), tangent(t0), point(t1, scale), tangent(t1)
pts = [[a[i] - ta[i] * tail for i in range(3)]]
pts += [point(t0 + (t1 - t0) * k / samples, scale) for k in range(samples + 1)]
pts += [[b[i] + tb[i] * tail for i in range(3)]]
length = sum(math.dist(pts[k], pts[k - 1]) for k in range(1, len(pts)))
length = math.floor(length * 1e4) / 1e4  # a little shorter than the polyline
nodes = round(length / 1.25e-3) + 1
apart = [pts[0][i] - pts[-1][i] for i in range(3)]
n = math.sqrt(sum(c * c for c in apart)); apart = [c / n for c in apart]
speed, pull_time = 0.25, 0.28
pull = [round(c * speed * pull_time, 6) for c in apart]
scene = {
    "version": 1,
    "name": "overhand knot tightened by pulling both ends",
    "description": "3-0 nylon with a loose overhand knot; both ends pulled apart at 0.25 m/s for 0.28 s, then held",
    "thread": {"material": {"preset": "nylon-3-0", "length": length, "nodes": nodes}},
    "shape": {"points": [[round(c, 7) for c in p] for p in pts]},
    "integrator": {"method": "implicit-euler", "dt": 0.001},
    "duration": 0.5,
    "output_interval": 0.01,
    "controls": [
        {"node": 0, "kind": "keyframes", "keyframes": [{"t": 0.0, "offset": [0, 0, 0]}, {"t": pull_time, "offset": pull}]},
        {"node": -1, "kind": "keyframes", "keyframes": [{"t": 0.0, "offset": [0, 0, 0]}, {"t": pull_time, "offset": [-c for c in pull]}]},
    ],
}
def write(name, scene):
    with open(os.path.join("data", "scenes", name), "w") as f:
        json.dump(scene, f, indent=1)
        f.write("\n")

write("overhand-tighten.json", scene)

# Catenary: pins 10 cm apart, a 15 cm thread started on a parabola of the same arc length.
half_span, length = 0.05, 0.15
def parabola(depth, n=200):
    return [[-half_span + 2 * half_span * k / n, 0.0, -depth * (1 - ((-half_span + 2 * half_span * k / n) / half_span) ** 2)] for k in range(n + 1)]
lo, hi = 0.0, length
for _ in range(100):
    mid = 0.5 * (lo + hi)
    p = parabola(mid)
    if sum(math.dist(p[k], p[k - 1]) for k in range(1, len(p))) < length: lo = mid
    else: hi = mid
catenary = {
    "version": 1,
    "name": "thread between two pins (catenary)",
    "description": "15 cm of 3-0 nylon hung between pins 10 cm apart; settles to a catenary: a perfect chain would sag 5.03 cm, bending stiffness holds nylon at about 4.9 cm",
    "thread": {"material": {"preset": "nylon-3-0", "length": length, "nodes": 120, "environment_damping_rate": 10}},
    "shape": {"points": [[round(c, 7) for c in q] for q in parabola(hi)]},
    "integrator": {"method": "implicit-euler", "dt": 0.001},
    "duration": 3.0,
    "output_interval": 0.05,
    "controls": [{"node": 0, "kind": "pinned"}, {"node": -1, "kind": "pinned"}],
    "switches": {"self_contact": False},
}
write("catenary.json", catenary)

# Thread handling (curriculum exercise 1): the same thread hung between two pins, as if both ends
# came out of tissue; the trainee lifts it at one point with each grasper in turn.
handling = dict(catenary)
handling["name"] = "thread handling"
handling["description"] = "15 cm of 3-0 nylon hung between two pins 10 cm apart: lift it with each grasper in turn and set it down"
handling["duration"] = 30.0
handling["switches"] = {"self_contact": True}
write("thread-handling.json", handling)
