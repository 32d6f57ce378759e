#!/usr/bin/env python3
"""Writes the bundled scenes whose shapes are computed: data/scenes/overhand-tighten.json (an
overhand knot: a trefoil cut open at its outermost point, tails along the tangent there, in 3-0
nylon, both ends pulled apart) and data/scenes/catenary.json (a thread hung between two pins,
started on a parabola of its own length), and the stitched pad scenes data/scenes/knot-tying.json,
needle-handoff.json and needle-pass.json. Run from the repository root."""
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

# The stitched pad scenes (knot tying, needle hand-off, needle pass): 3-0 nylon already through the
# pad's two marks. The points are the nodes themselves, one link apart, with a node exactly on each
# mark (a puncture then starts with no offset to take up): straight from the needle's swage down to
# the exit mark, an arc of equal chords through the tissue to the entry mark (the needle's bite,
# about 2 mm deep), then out along the arc's tangent and over onto the pad (a smooth curve: sharp
# corners in stiff nylon store bending energy that the first steps would release), the short tail
# lying along -x.
def bezier(p0, p1, p2, p3, t):
    u = 1 - t
    return [u ** 3 * p0[i] + 3 * u * u * t * p1[i] + 3 * u * t * t * p2[i] + t ** 3 * p3[i] for i in range(3)]

def polyline_length(pts):
    return sum(math.dist(pts[k], pts[k - 1]) for k in range(1, len(pts)))

def walk(curve, start, link, count):
    """count points one chord `link` apart along the dense polyline `curve`, after `start`."""
    out, here, k = [], start, 0
    while len(out) < count:
        while k + 1 < len(curve) and math.dist(curve[k + 1], here) < link:
            k += 1
        if k + 1 == len(curve):  # past the curve's end: go on along its last direction
            d = [curve[-1][i] - curve[-2][i] for i in range(3)]
            n = math.sqrt(sum(c * c for c in d))
            here = [here[i] + link * d[i] / n for i in range(3)]
        else:  # the chord meets the segment curve[k], curve[k+1] at distance `link`
            a, b = curve[k], curve[k + 1]
            lo, hi = 0.0, 1.0
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                q = [a[i] + mid * (b[i] - a[i]) for i in range(3)]
                lo, hi = (mid, hi) if math.dist(q, here) < link else (lo, mid)
            here = [a[i] + lo * (b[i] - a[i]) for i in range(3)]
        out.append(here)
    return out

def stitch_nodes(swage, exit_mark, entry_mark, bite_links, rest_height, tail, nominal_link=1.25e-3):
    run = math.dist(swage, exit_mark)
    links = round(run / nominal_link)
    link = run / links
    pts = [[swage[i] + (exit_mark[i] - swage[i]) * k / links for i in range(3)] for k in range(links + 1)]
    # The arc through both marks made of bite_links chords of length `link`: its radius by bisection.
    chord = 0.5 * math.dist(exit_mark, entry_mark)
    lo, hi = chord, 100 * chord
    for _ in range(200):
        radius = 0.5 * (lo + hi)
        lo, hi = (lo, radius) if bite_links * math.asin(link / (2 * radius)) > math.asin(chord / radius) else (radius, hi)
    half, step = math.asin(chord / radius), 2 * math.asin(link / (2 * radius))
    depth = radius - math.sqrt(radius * radius - chord * chord)
    centre = [0.5 * (exit_mark[0] + entry_mark[0]), 0.5 * (exit_mark[1] + entry_mark[1]), exit_mark[2] + radius - depth]
    for k in range(1, bite_links):  # angle from the downward vertical: +half at the exit (x > 0)
        a = half - step * k
        pts.append([centre[0] + radius * math.sin(a), centre[1], centre[2] - radius * math.cos(a)])
    pts.append(list(entry_mark))
    out = [-math.cos(half), 0.0, math.sin(half)]
    p0, p3 = entry_mark, [entry_mark[0] - 0.010, entry_mark[1], rest_height]
    p1, p2 = [p0[i] + 0.003 * out[i] for i in range(3)], [p3[0] + 0.004, p3[1], rest_height]
    over = [bezier(p0, p1, p2, p3, k / 2000) for k in range(2001)]
    pts += walk(over, list(entry_mark), link, round(tail / link))
    return pts, link, depth

with open(os.path.join("data", "scenes", "knot-tying.json")) as f:
    stitched = json.load(f)
env = stitched["environment"]
right = env["instruments"][1]
axis = right["direction"]
norm = math.sqrt(sum(c * c for c in axis)); axis = [c / norm for c in axis]
depth = 0.08  # the needle driver drawn back: a long end of about 8 cm from the needle to the exit mark
shift = [(depth - right["depth"]) * c for c in axis]
swage0 = stitched["shape"]["points"][0]  # the swage of the needle at the pose the file has now
right["depth"] = depth
env["pad"]["slit"] = [[0.0, -0.01, 0.0], [0.0, 0.01, 0.0]]  # 20 mm across the stitch, between the marks
env["needle"]["position"] = [round(env["needle"]["position"][i] + shift[i], 6) for i in range(3)]
swage = [round(swage0[i] + shift[i], 6) for i in range(3)]
pts, link, bite_depth = stitch_nodes(swage, [0.005, 0.0, 0.0], [-0.005, 0.0, 0.0], 9, 0.0002, 0.025)
stitched["thread"]["material"]["length"] = round(link * (len(pts) - 1), 9)
stitched["thread"]["material"]["nodes"] = len(pts)
stitched["shape"]["points"] = [[round(c, 9) for c in p] for p in pts]
stitched["description"] = ("FLS intracorporeal knot: 3-0 nylon already passed through both marks of the pad (a %.1f mm deep "
                           "bite; the long end rises to the needle in the right instrument, the short 25 mm tail lies on the pad)" % (1e3 * bite_depth))
write("knot-tying.json", stitched)
for name, title, text in (
        ("needle-handoff.json", "needle hand-off",
         "The needle in the right needle driver, the thread already through the pad's marks: pass the needle to the left grasper and back."),
        ("needle-pass.json", "needle pass",
         "The needle in the right needle driver over the pad; the thread already passes through the marks once (a first stitch): drive the needle through the marks again.")):
    scene = json.loads(json.dumps(stitched))
    scene["name"], scene["description"] = title, text
    write(name, scene)

# The whole FLS intracorporeal suture (data/scenes/fls-suture.json): the same pad, instruments and
# needle, but no stitch yet: the thread falls from the swage onto the pad 6 mm beside the marks (a
# smooth curve, one link apart) and lies there along -x; the trainee drives the needle through both
# marks, then ties.
suture = json.loads(json.dumps(stitched))
del suture["environment"]["stitch"]
landing = [0.012, 0.006, 0.0002]
p0, p3 = swage, landing
p1 = [swage[0] + 0.3 * (landing[0] - swage[0]), swage[1] + 0.3 * (landing[1] - swage[1]), swage[2] - 0.02]
p2 = [landing[0] + 0.012, landing[1], landing[2]]
fall = [bezier(p0, p1, p2, p3, k / 4000) for k in range(4001)]
nodes = [list(swage)] + walk(fall, list(swage), link, len(pts) - 1)  # same thread: as many links
suture["shape"]["points"] = [[round(c, 9) for c in p] for p in nodes]
suture["name"] = "FLS intracorporeal suture"
suture["description"] = ("FLS intracorporeal suture: 3-0 nylon from the needle in the right instrument lying on the pad beside "
                         "the marks; drive the needle through both marks, then tie the knot (double throw, single, single)")
suture["duration"] = 600.0
write("fls-suture.json", suture)
