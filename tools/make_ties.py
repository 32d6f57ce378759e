#!/usr/bin/env python3
"""Writes the instrument-tie scenes and trajectories (issue 9): data/scenes/instrument-tie.json (the
tissue bite's nodes pinned), data/scenes/instrument-tie-stitch.json (the same thread held by the
environment's stitch instead), data/scenes/instrument-tie-long.json and
data/trajectories/tie-KNOT-{left,right}.json. Run from the repository root after a build:
`python3 tools/make_ties.py [KNOT ...]` (KNOT: single, single-novice, square, square-novice, granny,
square-dropped, surgeon, fls, surgeon-tangled; default all; single-long is always written with its scene).

The scene: 3-0 nylon through a 1 cm bite, the long end rising steeply from the -x hole (away from the
camera) and held near its end by the right needle driver (short 10 mm jaws; they close on it in the
first keyframes), the short tail rising at 27 degrees from the +x hole, ahead of the left grasper.
The trocars are low side ports (12 cm out, 7.8 and 9 cm up) so that the right's shaft passes beyond
the left jaw tips while its tip circles them; every keyframe is checked against the 1.2 rad device
workspace.

One throw, the way surgeons tie intracorporeally: the left holds its closed jaws still over the
stitch, pointing across; the right carries the long end round them (a circle about their axis in a
plane 2 mm behind their tips, the long end's hole 12 mm further back so that the wrap's pull keeps
it towards the hinge, the right's roll turned so that the thread leaves its jaws across them); the
right comes in to slacken the wrap; the left opens a little, advances to the short tail, closes on
it at its jaws' middle, closes a little more and pulls it back through the wrap, which slides off
its jaw tips; both pull apart along the stitch line to lay the throw down. The geometry is computed
from the thread's nodes and the trocars, never typed in.

Later throws (square, granny; an expert and a novice square) are on data/scenes/instrument-tie-long.json
(40 mm more long end, bent towards the right trocar, and a 32 mm tail, with the wrap of LONG_SCENE):
after the first throw the left lets the tail go on its own side, the right wraps the left's jaws
held up over the knot, and the left takes the tail where a simulation of the plan so far puts it
(plan_later_throws(); this needs the built lapknot, LAPKNOT). The surgeon's knot starts with a
double throw, which that C-loop does not tie: plan_double_first_throw() has the left wait at the
tail while the right wraps its jaws. The FLS knot adds a third throw to it, of the first throw's sense.
The stitched scene is not tied yet (docs/ties.md lists what was measured)."""
import json, math, os

# ---------------------------------------------------------------- small vector helpers
def add(a, b): return [a[i] + b[i] for i in range(3)]
def sub(a, b): return [a[i] - b[i] for i in range(3)]
def mul(a, s): return [a[i] * s for i in range(3)]
def dot(a, b): return sum(a[i] * b[i] for i in range(3))
def cross(a, b): return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
def norm(a): return math.sqrt(dot(a, a))
def unit(a): return mul(a, 1.0 / norm(a))
def lerp(a, b, f): return add(a, mul(sub(b, a), f))
def rnd(p, digits=6): return [round(c, digits) for c in p]

# ---------------------------------------------------------------- the thread
HOLE_LONG = [-0.005, 0.0, 0.0]     # where the long end comes out of the pad
HOLE_SHORT = [0.005, 0.0, 0.0]     # where the short tail comes out
LONG_LENGTH = 0.048                # m from the hole to where the right holds the long end
LONG_EXTRA = 0.0                   # m of long end beyond that, bent along LONG_BEND (see below)
LONG_BEND = [1.0, 0.0, 0.0]        # direction of the extra long end: towards the right trocar
BEND_HANDLE = 0.006                # m, handles of the smooth corner between the two
LONG_EXTRA_LONG = 0.040            # m, the extra of data/scenes/instrument-tie-long.json
SHORT_LENGTH = 0.022               # m from the hole to the short tail's end
BITE_HANDLE = 0.0035               # m, Bezier handles of the bite (radius of curvature >= ~3 mm)
BITE_STRAIGHT = 0.0008             # m of straight thread under each hole
LINK = 0.0008                      # m, link length at full resolution

LONG_OUT = [0.3, 0.45, 0.84]       # the long end rises steeply, away from the camera (+y)
SHORT_OUT = [0.89, 0.06, 0.45]     # the short tail leaves at 27 degrees towards +x: ahead of the left jaws
LONG_OUT, SHORT_OUT = [c / math.sqrt(sum(v * v for v in LONG_OUT)) for c in LONG_OUT], [c / math.sqrt(sum(v * v for v in SHORT_OUT)) for c in SHORT_OUT]

def bezier(p0, p1, p2, p3, f):
    g = 1 - f
    return [g ** 3 * p0[i] + 3 * g * g * f * p1[i] + 3 * g * f * f * p2[i] + f ** 3 * p3[i] for i in range(3)]

def thread_polyline(samples=400):
    """Node 0 is the long end; the bite is a smooth cubic under the surface; the short tail last."""
    if LONG_EXTRA <= 0:
        pts = [add(HOLE_LONG, mul(LONG_OUT, LONG_LENGTH * (1 - k / 100))) for k in range(100)]
    else:
        # A longer long end (for later throws, which need more of it free): it rises LONG_LENGTH
        # along LONG_OUT, turns in a smooth corner and runs LONG_EXTRA on along LONG_BEND, so that
        # its end, where the right holds it, stays within the right's workspace.
        corner = add(HOLE_LONG, mul(LONG_OUT, LONG_LENGTH))
        bend = unit(LONG_BEND)
        c = min(BEND_HANDLE, 0.5 * LONG_EXTRA)
        a_pt, b_pt = sub(corner, mul(LONG_OUT, c)), add(corner, mul(bend, c))
        pts = [lerp(add(corner, mul(bend, LONG_EXTRA)), b_pt, k / 50) for k in range(50)]
        pts += [[(1 - f) ** 2 * b_pt[i] + 2 * f * (1 - f) * corner[i] + f * f * a_pt[i] for i in range(3)]
                for f in (k / 100 for k in range(100))]
        pts += [lerp(a_pt, HOLE_LONG, k / 100) for k in range(100)]
    # Straight for BITE_STRAIGHT under each hole: the free tails then leave a pinned straight piece
    # (no curvature jump at the last pinned node, whose bending moment would swing the tail).
    p0, p3 = add(HOLE_LONG, mul(LONG_OUT, -BITE_STRAIGHT)), sub(HOLE_SHORT, mul(SHORT_OUT, BITE_STRAIGHT))
    pts += [lerp(HOLE_LONG, p0, k / 10) for k in range(10)]
    a, d = add(p0, mul(LONG_OUT, -BITE_HANDLE)), sub(p3, mul(SHORT_OUT, BITE_HANDLE))
    pts += [bezier(p0, a, d, p3, k / samples) for k in range(samples)]
    pts += [lerp(p3, HOLE_SHORT, k / 10) for k in range(10)]
    pts += [add(HOLE_SHORT, mul(SHORT_OUT, SHORT_LENGTH * k / 100)) for k in range(101)]
    return pts

def resample(pts, link):
    """Nodes at arc-length spacing `link` along the polyline (what make_state_along does)."""
    cum = [0.0]
    for k in range(1, len(pts)): cum.append(cum[-1] + norm(sub(pts[k], pts[k - 1])))
    count = int(cum[-1] / link) + 1
    nodes, j = [], 0
    for n in range(count):
        s = n * link
        while j + 1 < len(cum) - 1 and cum[j + 1] < s: j += 1
        f = (s - cum[j]) / (cum[j + 1] - cum[j])
        nodes.append(lerp(pts[j], pts[j + 1], f))
    return nodes, (count - 1) * link

# ---------------------------------------------------------------- instruments
# Low side ports: the right's shaft must stay clear of the left jaws while its tip circles them
# (the shaft passes beyond the left jaw tips when it is over their axis), and every pose must stay
# within 1.2 rad of the trocar axis (the device workspace).
PIVOT = {"left": [-0.12, -0.01, 0.078], "right": [0.12, -0.01, 0.09]}
# The jaws take the node nearest their middle, so the thread is held there. They close only to HOLD:
# fully closed jaws are one capsule on the axis, and the held node's neighbours would be inside it.
GRIP_ALONG = {"left": 0.0075, "right": 0.005}
JAW_LENGTH = {"left": 0.015, "right": 0.010}   # the right is a needle driver: short jaws, which stay
                                               # clear of the left jaws while it circles them
WRAP_ALONG = 0.013                 # m from the left hinge to the wrap
WRAP_AHEAD = 0.012                 # m the wrap's plane lies ahead of the long end's hole (tension keeps the wrap towards the hinge)
WRAP_HEIGHT = 0.022                # m above the pad of the wrap (the circle's lowest point stays above it)
ORBIT_RADIUS = 0.012               # m, the right's circle about the left jaws (its shaft then passes beyond their tips)
LATER_WRAP_HEIGHT = 0.022          # m: the wrap of the second and later throws
LATER_ORBIT_RADIUS = 0.012
SLACK = 0.4                        # the right comes this fraction of the way in to the jaws after the wrap
OPEN = 0.35                        # jaw opening to take the tail
PULL = {"left": [-0.0105, -0.004, 0.008], "right": [0.022, 0.004, 0.008]}  # grips when the throw is laid down
PULL_RIGHT_LONG = [0.062, 0.004, 0.008]  # the right's, with the long-end scene's LONG_EXTRA_LONG more long end
TAIL_STUB = 5                      # links of tail beyond the left's grip when it takes the tail
# The long-end scene also has a longer tail (10 mm more), which later throws need (docs/ties.md),
# and its own wrap: these values were found by a random search over the single throw's parameters
# (19 of 200 random sets tied a clean throw with more than 24 mm of tail left free; 29 of 30 sets
# within 2% of this one do).
LONG_SCENE = {
    "LONG_EXTRA": LONG_EXTRA_LONG, "SHORT_LENGTH": 0.032, "TAIL_STUB": 2,
    "ORBIT_RADIUS": 0.0092, "WRAP_ALONG": 0.0113, "WRAP_AHEAD": 0.0073, "WRAP_HEIGHT": 0.0235,
    "SLACK": 0.2, "OPEN": 0.48, "TAKE_ALONG": 0.006, "HOLD_TIGHT": 0.235,
    "PULL": {"left": [-0.019, -0.004, 0.0076], "right": PULL_RIGHT_LONG},
}
HOLD_RIGHT = 0.29                  # short jaws are nearer their hinge at the grip: held a little wider
TAKE_ALONG = 0.0075                # m from the left hinge where its jaws take the tail
HOLD_TIGHT = 0.2                  # the left's jaws once the tail is held (above grasp_below, 0.15)
NOVICE_SLOWER = 1.5                # a novice's moves take this much longer
NOVICE_PULL = 0.0015                # m further apart a novice pulls the tails at the end
STITCH_DRAG = 3.0                  # N, puncture_drag of the stitched scene
STITCH_FRICTION = 1.0              # puncture_friction of the stitched scene
KNOT = [0.0, 0.0, 0.002]           # about where a throw is laid down, between the holes
EASE = 0.3                        # the right comes this fraction of the way towards the knot before the left lets go
LIFT = 0.006                       # m the left lifts its open jaws off the released tail
RELEASE = 0.45                     # jaw opening that lets the tail go (above release_above, 0.3)
BACK_OFF = 0.010                   # m the left backs off from the released tail before the next wrap
HOLD = 0.25                        # jaw opening while holding (grasped below 0.3, released above it)
SELF_FRICTION = 0.2                # monofilament nylon on itself
INSTRUMENT_INDEX = {"left": 0, "right": 1}

def tip_for(side, grip):
    """Tip (hinge) that puts the jaws' grip point on `grip`: hinge, grip and pivot are on the shaft axis."""
    p = PIVOT[side]
    d = sub(grip, p)
    n = norm(d)
    return add(p, mul(d, (n - GRIP_ALONG[side]) / n))

def axis_at(side, grip):
    return unit(sub(grip, PIVOT[side]))

def roll_facing(side, grip, towards):
    """Roll (physics convention: 0 opens the jaws along normalise(z x d)) that turns the jaws' width
    axis w = d x u towards `towards`: a thread held at the grip and pulled that way leaves across
    the jaws, through their gap, instead of being bent round one of them."""
    d = axis_at(side, grip)
    e1 = unit(cross([0, 0, 1], d))
    e2 = cross(d, e1)
    r = sub(towards, grip)
    r = unit(sub(r, mul(d, dot(r, d))))
    u = cross(r, d)                     # then d x u = r
    return math.atan2(dot(u, e2), dot(u, e1))

class Track:
    """Keyframes of one instrument: grip-point positions, jaw openings and rolls over time. With
    `face` set to a point, each new keyframe's roll turns the jaws' width axis towards it."""
    def __init__(self, side, grip, jaw):
        self.side, self.face = side, None
        self.keys = [(0.0, grip, jaw, 0.0)]
    @property
    def t(self): return self.keys[-1][0]
    @property
    def grip(self): return self.keys[-1][1]
    @property
    def jaw(self): return self.keys[-1][2]
    @property
    def roll(self): return self.keys[-1][3]
    def add_key(self, t, grip, jaw):
        roll = self.roll
        if self.face is not None:
            target = roll_facing(self.side, grip, self.face)
            roll += math.remainder(target - roll, math.pi)   # w and -w alike: the least turn
        self.keys.append((t, grip, jaw, roll))
    def hold(self, duration):
        if duration > 0: self.add_key(self.t + duration, self.grip, self.jaw)
    def jaws(self, opening, duration):
        self.add_key(self.t + duration, self.grip, opening)
    def move(self, target, duration, steps=3, jaw=None):
        """Straight line in `steps` keyframes (so Catmull-Rom cannot bow it much)."""
        start, t0 = self.grip, self.t
        for k in range(1, steps + 1):
            self.add_key(t0 + duration * k / steps, lerp(start, target, k / steps), self.jaw if jaw is None else jaw)
    def arc(self, centre, e1, e2, radius, phi0, phi1, duration, per_key=math.radians(30)):
        steps = max(2, int(math.ceil(abs(phi1 - phi0) / per_key)))
        t0 = self.t
        for k in range(1, steps + 1):
            phi = phi0 + (phi1 - phi0) * k / steps
            p = add(centre, add(mul(e1, radius * math.cos(phi)), mul(e2, radius * math.sin(phi))))
            self.add_key(t0 + duration * k / steps, p, self.jaw)
    def wait_until(self, t):
        if t > self.t + 1e-4: self.add_key(t, self.grip, self.jaw)  # keyframe times are written to 0.1 ms
    def json(self, description):
        for t, g, j, r in self.keys:  # the device workspace: at most 1.2 rad from the trocar axis (-z)
            d = unit(sub(tip_for(self.side, g), PIVOT[self.side]))
            assert math.acos(-d[2]) < 1.19, f"{self.side} at t = {t:.2f} s: {math.acos(-d[2]):.3f} rad from the trocar axis"
        frames = [{"t": round(t, 4), "tip": rnd(tip_for(self.side, g)), "roll": round(r, 4), "jaw": round(j, 3)}
                  for t, g, j, r in self.keys]
        return {"description": description, "pivot": PIVOT[self.side], "keyframes": frames}

# ---------------------------------------------------------------- the tie
def plan_tie(nodes, wraps_per_throw, senses, novice=False):
    """Trajectories for a knot: one throw per entry of wraps_per_throw/senses (+1 anticlockwise about
    the left jaws' axis seen from behind the left instrument, -1 clockwise). A novice takes longer
    (NOVICE_SLOWER), wastes motion (the left wanders before it settles, the right lifts the long end
    and hesitates before the wrap) and lays the throw down harder (NOVICE_PULL further apart)."""
    n = len(nodes)
    long_grip = 3                                   # the right jaws hold node 3 of the long end
    tail_grip = n - 1 - TAIL_STUB                   # the left takes the tail TAIL_STUB links from its end
    s = NOVICE_SLOWER if novice else 1.0
    right = Track("right", nodes[long_grip], 0.45)
    # The left jaws' wrap point: over the stitch, with the long end's hole in the wrap's plane.
    d0 = axis_at("left", [0.0, 0.0, WRAP_HEIGHT])
    delta = -WRAP_HEIGHT * d0[2] / d0[0]
    wrap_centre0 = add([HOLE_LONG[0] + delta, 0.0, WRAP_HEIGHT], mul(d0, WRAP_AHEAD))
    left = Track("left", add(wrap_centre0, mul(axis_at("left", wrap_centre0), GRIP_ALONG["left"] - WRAP_ALONG)), 0.0)
    right.jaws(HOLD_RIGHT, 0.15 * s)                # the right closes on the long end
    right.hold(0.1 * s)
    left.wait_until(right.t)
    if novice:
        home = left.grip
        for detour in ([0.004, -0.007, -0.002], [-0.004, 0.006, -0.003], [0.003, 0.003, 0.002]):
            left.move(add(home, detour), 0.35 * s, steps=2)
        left.move(home, 0.35 * s, steps=2)
        start = right.grip
        right.move(add(start, [0.006, -0.003, 0.001]), 0.4 * s, steps=2)
        right.move(add(start, [0.001, 0.005, -0.003]), 0.3 * s, steps=2)
        right.move(start, 0.3 * s, steps=2)
        right.wait_until(left.t)
        left.wait_until(right.t)
    pull = {side: add(p, mul(unit(sub(p, KNOT)), NOVICE_PULL if novice else 0.0)) for side, p in PULL.items()}
    target = nodes[tail_grip]                        # where the tail is taken (first throw: as laid)
    for throw, (wraps, sense) in enumerate(zip(wraps_per_throw, senses)):
        if throw > 0:
            # The left lets the tail go where it laid the last throw down and backs off along its
            # axis, jaws closing again, until the tail's end lies ahead of its jaws: the same
            # picture as the first throw, on the other side of the knot.
            target = pull["left"]
            # First the right eases off (with the long end pulled and the tail free, the throw
            # would slide off the tail's end), then the left opens.
            right.move(lerp(right.grip, KNOT, EASE), 0.2 * s, steps=1)
            left.wait_until(right.t)
            left.jaws(RELEASE, 0.15 * s)
            d_t = axis_at("left", target)
            left.move(add(target, [0.0, 0.0, LIFT]), 0.3 * s, steps=2)     # up off the tail, not along it
            left.move(sub(target, mul(d_t, BACK_OFF)), 0.4 * s, steps=2)
            left.jaws(0.0, 0.2 * s)
            # Up to the first throw's wrap height: circled lower, the right's jaws would reach the pad.
            g = left.grip
            centre_z = g[2] + axis_at("left", g)[2] * (WRAP_ALONG - GRIP_ALONG["left"])
            left.move(add(g, [0.0, 0.0, LATER_WRAP_HEIGHT - centre_z]), 0.3 * s, steps=2)
            right.wait_until(left.t)
        # The left's jaws over the stitch, closed, pointing across.
        grip_l = left.grip
        d = axis_at("left", grip_l)
        hinge = sub(grip_l, mul(d, GRIP_ALONG["left"]))
        centre = add(hinge, mul(d, WRAP_ALONG))
        up = unit(sub([0, 0, 1], mul(d, d[2])))
        e2 = cross(d, up)
        radius = ORBIT_RADIUS if throw == 0 else LATER_ORBIT_RADIUS
        # Where the right starts its circle: on the side of the long end (behind the jaws: -x).
        start_dir = unit(sub(right.grip, centre))
        start_dir = unit(sub(start_dir, mul(d, dot(start_dir, d))))
        phi_start = math.atan2(dot(start_dir, e2), dot(start_dir, up))
        right.face = centre                          # the long end leaves the right's jaws towards the wrap
        right.move(add(centre, add(mul(up, radius * math.cos(phi_start)), mul(e2, radius * math.sin(phi_start)))), 0.4 * s)
        turn = sense * (2 * math.pi * wraps + math.radians(60))
        right.arc(centre, up, e2, radius, phi_start, phi_start + turn, (0.6 + 0.5 * wraps) * s)
        # The right then comes in towards the jaws: the wrap goes slack and the stiff nylon springs
        # open into a loose loop around them (a tight coil would grip the jaws: with mu = 0.3 a
        # full turn holds more than the pull on its ends, so it could not slide off them later).
        right.move(lerp(right.grip, centre, SLACK), 0.3 * s)
        left.wait_until(right.t)
        # The left opens a little and advances to the tail (the loose loop stays where it is, the
        # jaws go on through it), and closes on the tail.
        # The jaws open a little (opening spreads the wrap on them, pulling thread through it: the
        # right comes in further meanwhile) and take the tail at their middle: the node nearest it
        # is the one taken, not one of the wrap's. (Opened before the wrap instead, the wrap on the
        # open jaws pulled harder and the closing jaws then pinched it.)
        left.jaws(OPEN, 0.2 * s)
        right.move(lerp(right.grip, centre, SLACK), 0.2 * s, steps=1)
        d_t = axis_at("left", target)
        grip_at = sub(target, mul(d_t, TAKE_ALONG - GRIP_ALONG["left"]))  # the tail TAKE_ALONG from the hinge
        left.move(sub(grip_at, mul(d_t, 0.008)), 0.35 * s, steps=2)
        left.move(grip_at, 0.3 * s, steps=2)
        left.jaws(HOLD, 0.2 * s)
        left.hold(0.1 * s)
        right.wait_until(left.t)
        # Back through the loop, which slides off the left jaw tips over the tail, the right
        # holding still; then both pull apart along the stitch line, slowly, to lay the throw down.
        left.jaws(HOLD_TIGHT, 0.1 * s)               # nearly parallel jaws: the wrap slips off their tips
        left.move(pull["left"], 1.2 * s, steps=4)
        right.wait_until(left.t)
        right.move(pull["right"], 1.2 * s, steps=4)
        left.hold(0.3 * s)
        right.hold(0.3 * s)
    end = max(left.t, right.t) + 0.2
    left.wait_until(end)
    right.wait_until(end)
    return left, right, long_grip, tail_grip

# ---------------------------------------------------------------- scene
def initial_pose(track):
    t, grip, jaw, roll = track.keys[0]
    tip = tip_for(track.side, grip)
    d = sub(tip, PIVOT[track.side])
    return {"name": track.side, "pivot": PIVOT[track.side], "direction": rnd(unit(d)), "depth": round(norm(d), 6), "roll": roll, "jaw_opening": jaw,
            "geometry": {"jaw_length": JAW_LENGTH[track.side]}}

def scene_json(name, nodes, length, description, tracks, stitched=False):
    """stitched: the tissue holds the thread by the environment's stitch (a ring at each puncture,
    the bridge kept inside the pad); otherwise the bite's nodes are pinned where they are laid."""
    pinned = [] if stitched else [k for k, p in enumerate(nodes) if p[2] < 2e-4]
    pts = [rnd(p, 7) for p in thread_polyline(100)]  # the loader places the nodes along it as resample() does
    left0, right0 = initial_pose(tracks[0]), initial_pose(tracks[1])
    scene = {
        "version": 1,
        "name": name,
        "description": description,
        # Nylon on itself: friction is what holds a laid-down throw once its ends are let go.
        "thread": {"material": {"preset": "nylon-3-0", "length": round(length, 7), "nodes": len(nodes), "self_friction": SELF_FRICTION}},
        "shape": {"points": pts},
        "integrator": {"method": "implicit-euler", "dt": 0.001},
        "duration": 10.0,
        "output_interval": 0.01,
        "environment": {
            "friction": 0.3,
            "instruments": [left0, right0],
            "pad": {"centre": [0, 0, -0.005], "size": [0.06, 0.03, 0.01],
                    "marks": [HOLE_LONG, HOLE_SHORT]},
        },
    }
    if pinned:
        scene["controls"] = [{"node": k, "kind": "pinned"} for k in pinned]
    if stitched:  # the needle went in at the short tail's hole and out at the long end's
        # The tissue's grip on the thread (the default 0.02 N of drag lets the wrap draw the thread
        # through the stitch, and the tail the left is to take then moves).
        scene["environment"]["puncture_drag"] = STITCH_DRAG
        scene["environment"]["puncture_friction"] = STITCH_FRICTION
        scene["environment"]["stitch"] = [{"position": HOLE_LONG, "normal": [0, 0, 1], "kind": "exit"},
                                          {"position": HOLE_SHORT, "normal": [0, 0, 1], "kind": "entry"}]
    return scene

def write(path, data):
    with open(path, "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")

# ---------------------------------------------------------------- later throws, planned from the simulated state
# On the long-end scene, after the first throw: the left lets the tail go where it laid it (it lies
# on the pad on the left's side, -x) and backs off; the right carries the long end round the left's
# closed jaws, held up over the knot; the left opens, comes down onto the tail where the simulation
# says it now lies (the released tail creeps towards the knot as the wrap pulls on it), takes it,
# backs out along its axis (the wrap slides off its jaw tips over the tail) and both lay the throw
# down. The hands do not cross, so the wrap's sense decides the knot: the first throw's sense again
# gives a granny, the opposite sense a square knot. The opposite sense needs about 1.5 turns of the
# orbit (the long end already lies half a turn round the jaws when it starts). The values were found
# by random search (docs/ties.md).
LAPKNOT = os.environ.get("LAPKNOT", os.path.join("build", "apps", "lapknot", "lapknot"))
LATER_KNOT = [0.004, 0.0, 0.003]   # where the laid-down first throw lies on the long-end scene
RELEASE_BACK = 0.012               # m the left backs off along its axis from the released tail
RELEASE_LIFT = 0.005               # m it then lifts its open jaws
RELEASE_DWELL = 0.5                # s both hold still after the release
TAKE_BACK_OFF = 0.006              # m short of the tail, along the left's axis, where its approach starts
DROPPED = 0.6                      # jaw opening of a tail dropped as the left backs out (above release_above, 0.3)
SECOND_THROW = {
    # ease: fraction of the way the right comes towards the knot before the left lets the tail go;
    # wrap_off: wrap centre from LATER_KNOT; wrap_along: m from the left hinge to the wrap;
    # orbit: m, the right's circle; sense: +1 as the first throw; over: degrees beyond one turn;
    # slack: fraction of the way the right comes in after the wrap; open: the left's jaws as it
    # comes down; take: the tail node taken; take_dz: m above it; approach_dz: m higher the approach
    # starts; feed: fraction of the way the right comes towards the knot meanwhile; back: m the left
    # backs out along its axis with the tail; pull_left/pull_right: grips when the throw is laid down.
    "square": {"ease": 0.07852, "wrap_off": [-0.00822, -0.00476, 0.02275], "wrap_along": 0.00608, "orbit": 0.00827,
               "sense": -1, "over": 200, "slack": 0.21575, "open": 0.47609, "take": 162, "take_dz": 0.00009,
               "approach_dz": 0.0052, "feed": 0.38987, "back": 0.01461,
               "pull_left": [-0.01614, -0.00769, 0.01241], "pull_right": [0.04573, -0.0002, 0.00732]},
    "granny": {"ease": 0.06698, "wrap_off": [-0.01029, 0.00243, 0.02582], "wrap_along": 0.01158, "orbit": 0.00908,
               "sense": +1, "over": 47.46, "slack": 0.12905, "open": 0.48884, "take": 157, "take_dz": 0.00045,
               "approach_dz": 0.00684, "feed": 0.38876, "back": 0.00895,
               "pull_left": [-0.01697, -0.0037, 0.0086], "pull_right": [0.05769, 0.00484, 0.0072]},
    # The surgeon's knot's second throw, after the double first throw (DOUBLE_FIRST["surgeon"]): the other sense.
    "surgeon": {"ease": 0.2826510500495375, "wrap_off": [0.0018830953230400023, 0.001603023828827127, 0.022215205343862968],
                "wrap_along": 0.010512572126683578, "orbit": 0.011559145098637476, "sense": -1, "over": 219.05447376885607,
                "slack": 0.2953540778233697, "open": 0.4343338972768761, "take": 162, "take_dz": 0.0005263428463458631,
                "approach_dz": 0.00021472502291943529, "feed": 0.10853307780710447, "back": 0.008566230674764037,
                "pull_left": [-0.019843371695788703, -0.0031391532809107066, 0.01599320985419597], "pull_right": [0.05287922022887889, 0.0035619223149437884, 0.007093081424901338]},
    # The FLS knot's third throw, after the surgeon's two: the first throw's sense again (so it
    # alternates with the second). Re-found after the pass-through guard changed the physics
    # (issue 30): `search_ties.py --after surgeon --around fls-third --spread 0.05`, its first draw,
    # the tail taken 2 links nearer its end (node 160, not 158: every clean draw taking 158 peaked
    # at 29-30 N as the left backed out with the tail; 162 breaks the thread).
    "fls-third": {"ease": 0.1175921522092553, "wrap_along": 0.007258071123643608,
                 "orbit": 0.012058769889686112, "over": 138.19816455709233, "slack": 0.2030285934822251,
                 "open": 0.5227652791700049, "take": 160, "take_dz": 0.0003792892959843802,
                 "approach_dz": 0.0028113124037571864, "feed": 0.07327006651312619,
                 "back": 0.013891083380674324,
                 "wrap_off": [-0.00721057306992067, -0.0061228844555719876, 0.024445665657858346],
                 "pull_left": [-0.015208490687345703, 0.0005881136007273779, 0.013180667945209829],
                 "pull_right": [0.042615597945915164, 0.0003900358036265112, 0.009001306259067485],
                 "sense": 1},
}

def simulate(scene_path, left, right):
    """The thread's nodes at the end of the two tracks so far, simulated with `lapknot run`."""
    import subprocess, tempfile
    if not os.path.exists(LAPKNOT):
        raise SystemExit(f"make_ties.py: {LAPKNOT} not found: later throws are planned from the simulated state, so build first (make build) or set LAPKNOT")
    with tempfile.TemporaryDirectory() as d:
        paths = [os.path.join(d, n) for n in ("left.json", "right.json", "out.json")]
        write(paths[0], left.json("planning"))
        write(paths[1], right.json("planning"))
        subprocess.run([LAPKNOT, "run", scene_path, "--left", "scripted:" + paths[0], "--right", "scripted:" + paths[1],
                        "--out", paths[2]], check=True, capture_output=True)
        with open(paths[2]) as f:
            return json.load(f)["frames"][-1]["points"]

def release_tail(left, right, p, s=1.0):
    """The right eases off, the left opens wide where the tail lies, backs off along its axis, lifts
    and closes; then both hold still. s: how much longer each move takes (a novice)."""
    right.move(lerp(right.grip, LATER_KNOT, p["ease"]), 0.3 * s, steps=1)
    left.wait_until(right.t)
    left.jaws(1.0, 0.15 * s)
    left.move(sub(left.grip, mul(axis_at("left", left.grip), RELEASE_BACK)), 0.5 * s, steps=2)
    left.move(add(left.grip, [0.0, 0.0, RELEASE_LIFT]), 0.3 * s, steps=1)
    left.jaws(0.0, 0.2 * s)
    left.hold(RELEASE_DWELL)
    right.wait_until(left.t)

def circle_left_jaws(left, right, along, radius, turn, approach, duration):
    """The right carries the long end round the left's axis: to its circle of `radius` about the
    point `along` m from the left hinge (starting on the right's own side), then `turn` rad round it
    (positive anticlockwise seen from behind the left), the thread leaving its jaws towards the
    centre. Returns the centre."""
    d = axis_at("left", left.grip)
    centre = add(sub(left.grip, mul(d, GRIP_ALONG["left"])), mul(d, along))
    up = unit(sub([0, 0, 1], mul(d, d[2])))
    e2 = cross(d, up)
    start_dir = unit(sub(right.grip, centre))
    start_dir = unit(sub(start_dir, mul(d, dot(start_dir, d))))
    phi = math.atan2(dot(start_dir, e2), dot(start_dir, up))
    right.face = centre
    right.move(add(centre, add(mul(up, radius * math.cos(phi)), mul(e2, radius * math.sin(phi)))), approach)
    right.arc(centre, up, e2, radius, phi, phi + turn, duration)
    return centre

def later_wrap(left, right, p, s=1.0, novice=False):
    """The left's closed jaws up over the knot; the right circles them (sense, one turn and `over`
    more), comes in; the left opens; both hold (the state the tail is then taken from). A novice
    (s times slower) first wanders with the left and lifts the long end and hesitates with the right."""
    centre0 = add(LATER_KNOT, p["wrap_off"])
    d = axis_at("left", centre0)
    target = add(centre0, mul(d, GRIP_ALONG["left"] - p["wrap_along"]))
    if novice:
        for detour in ([0.003, 0.006, 0.004], [-0.004, -0.004, 0.006]):
            left.move(add(target, detour), 0.35 * s, steps=2)
        start = right.grip
        right.move(add(start, [-0.004, 0.004, 0.008]), 0.4 * s, steps=2)
        right.move(start, 0.3 * s, steps=2)
        right.wait_until(left.t)
        left.wait_until(right.t)
    left.move(target, 0.5 * s, steps=2)
    right.wait_until(left.t)
    centre = circle_left_jaws(left, right, p["wrap_along"], p["orbit"], p["sense"] * (2 * math.pi + math.radians(p["over"])), 0.5 * s, 1.1 * s)
    right.move(lerp(right.grip, centre, p["slack"]), 0.3 * s)
    left.wait_until(right.t)
    left.jaws(p["open"], 0.2 * s)
    right.wait_until(left.t)
    left.hold(0.2)
    right.hold(0.2)

def take_tail_and_lay_down(left, right, p, nodes_now, s=1.0, novice=False, drop=False):
    """The left comes down onto tail node p["take"] where it lies in nodes_now, takes it and backs
    out along its axis through the wrap; both pull apart to lay the throw down (a novice s times
    slower, and NOVICE_PULL further apart). drop: the left's jaws slip open once it has the tail,
    so that it backs out without it (a failed throw, for the assessment to score as one)."""
    node = nodes_now[p["take"]]
    grip_at = [node[0], node[1], node[2] + p["take_dz"]]
    d = axis_at("left", grip_at)
    right.move(lerp(right.grip, LATER_KNOT, p["feed"]), 0.8 * s, steps=2)
    left.move(add(sub(grip_at, mul(d, TAKE_BACK_OFF)), [0.0, 0.0, p["approach_dz"]]), 0.5 * s, steps=2)
    left.move(grip_at, 0.3 * s, steps=2)
    left.jaws(HOLD, 0.2 * s)
    left.hold(0.1 * s)
    right.wait_until(left.t)
    left.jaws(DROPPED if drop else HOLD_TIGHT, 0.1)
    left.move(sub(left.grip, mul(d, p["back"])), 0.8 * s, steps=3)
    right.wait_until(left.t)
    pull = {side: add(q, mul(unit(sub(q, LATER_KNOT)), NOVICE_PULL if novice else 0.0))
            for side, q in (("left", p["pull_left"]), ("right", p["pull_right"]))}
    left.move(pull["left"], 1.0 * s, steps=3)
    right.move(pull["right"], 1.0 * s, steps=3)
    left.hold(0.3)
    right.wait_until(left.t)
    right.hold(0.3)
    left.wait_until(right.t)

# ---------------------------------------------------------------- the double first throw
# The surgeon's and FLS knots start with a double throw. plan_tie()'s C-loop does not tie one: its
# left advances some 26 mm through the wrap to reach the tail, and through two turns that pulls
# the thread past its breaking load (docs/ties.md). Here the left goes to the tail first, with its
# jaws closed, just short of where it will take it; the right then winds the long end twice round
# its jaws there, near the hinge, where the tail does not cross the circle. The left then opens,
# advances the last few millimetres onto the tail, takes it near its end and backs out, and the
# double wrap slides off its jaw tips over the tail. The values were found by random search
# (docs/ties.md, "The double first throw"). The outcome is chaotic in them (rounded to a
# micrometre, the same plan broke the thread), so they are kept as the search drew them. The
# surgeon's set was re-found after the pass-through guard (issue 30) with
# `search_ties.py --double surgeon --spread 0.01` (docs/ties.md, "After the pass-through guard").
DOUBLE_FIRST = {  # parameter sets of plan_double_first_throw()
    # pre_back, pre_up: m short of the take along the left's axis, and above it, where the left
    # waits with closed jaws during the wrap; wrap_at: m from the left hinge to the wrap's centre;
    # orbit: m, the right's circle; over: degrees beyond the whole turns; slack: fraction of the way
    # the right comes in after the wrap; open: the left's jaws as it advances onto the tail;
    # take_along: m from the hinge where the jaws take it; stub: links of tail beyond them;
    # hold_tight: the jaws as the left backs out; feed: fraction of the way the right comes towards
    # the long end's hole meanwhile; pull_left_x, pull_right_x: where the throw is laid down.
    "surgeon": {
        "pre_back": 0.0034280885419379647, "pre_up": 0.0008148290582144052,
        "wrap_at": 0.0014910109047410463, "orbit": 0.008510497654154023, "over": 260.7653691588565,
        "slack": 0.2629191429509434, "open": 0.4572508649139298, "take_along": 0.007012665332658093,
        "stub": 2, "hold_tight": 0.21683824142486494, "feed": 0.2860532733815829,
        "pull_left_x": -0.023533045401449317, "pull_right_x": 0.0512283713037422,
    },
    # A double throw that tangles, for the assessment to score as the failed attempt it is (a draw
    # of the same search): a smaller circle about a point just behind the hinge, and the right
    # feeding more long end in as the left backs out. The thread ends in a 7_1 knot, the two
    # strands twisted seven half-turns round each other: none of the surgical knots ("other").
    "tangled": {
        "pre_back": 0.001257218103906662, "pre_up": 0.003894635490777075, "wrap_at": -0.000913342651534651,
        "orbit": 0.006536004919314421, "over": 269.66122351781553, "slack": 0.1804847895532508,
        "open": 0.5701344203353795, "take_along": 0.007562003192865029, "stub": 4,
        "hold_tight": 0.2026345921982345, "feed": 0.4978620014895498, "pull_left_x": -0.021453160257447115,
        "pull_right_x": 0.05189403340067329,
    },
}

def plan_double_first_throw(nodes, p, wraps=2, sense=+1):
    """The long-end scene's first throw with `wraps` turns (p: a DOUBLE_FIRST set): the left waits at
    the tail while the right wraps its jaws. Returns the two tracks."""
    tail_grip = len(nodes) - 1 - p["stub"]
    right = Track("right", nodes[3], 0.45)
    # The scene's start pose of the left, as plan_tie()'s: its wrap point over the stitch.
    d0 = axis_at("left", [0.0, 0.0, WRAP_HEIGHT])
    delta = -WRAP_HEIGHT * d0[2] / d0[0]
    wrap_centre0 = add([HOLE_LONG[0] + delta, 0.0, WRAP_HEIGHT], mul(d0, WRAP_AHEAD))
    left = Track("left", add(wrap_centre0, mul(axis_at("left", wrap_centre0), GRIP_ALONG["left"] - WRAP_ALONG)), 0.0)
    right.jaws(HOLD_RIGHT, 0.15)
    right.hold(0.1)
    left.wait_until(right.t)
    target = nodes[tail_grip]
    d = axis_at("left", target)
    grip_at = sub(target, mul(d, p["take_along"] - GRIP_ALONG["left"]))
    up = unit(sub([0, 0, 1], mul(d, d[2])))
    left.move(add(sub(grip_at, mul(d, p["pre_back"])), mul(up, p["pre_up"])), 0.6, steps=2)
    right.wait_until(left.t)
    # The right's circle round the left's axis, wrap_at from its hinge.
    turn = sense * (2 * math.pi * wraps + math.radians(p["over"]))
    centre = circle_left_jaws(left, right, p["wrap_at"], p["orbit"], turn, 0.4, 0.6 + 0.5 * wraps)
    right.move(lerp(right.grip, centre, p["slack"]), 0.3)
    left.wait_until(right.t)
    # The left opens, advances onto the tail and takes it; then it backs out through the wrap while
    # the right feeds long end towards its hole, and both lay the throw down.
    left.jaws(p["open"], 0.2)
    left.move(grip_at, 0.4, steps=2)
    left.jaws(HOLD, 0.2)
    left.hold(0.1)
    right.wait_until(left.t)
    left.jaws(p["hold_tight"], 0.1)
    t_out = left.t
    left.move([p["pull_left_x"], -0.004, 0.008], 1.2, steps=4)
    right.wait_until(t_out)
    right.move(lerp(right.grip, HOLE_LONG, p["feed"]), 0.6, steps=2)
    right.wait_until(left.t)
    right.move([p["pull_right_x"], 0.004, 0.008], 1.2, steps=4)
    left.hold(0.3)
    right.hold(0.3)
    end = max(left.t, right.t) + 0.2
    left.wait_until(end)
    right.wait_until(end)
    return left, right

def plan_later_throws(scene_path, nodes, throws, novice=False, drop_last=False, double_first=None):
    """The long-end scene's first throw (plan_tie, or plan_double_first_throw with the DOUBLE_FIRST
    set named double_first),
    then each entry of `throws` (a SECOND_THROW parameter set), each tail taken where the
    simulation of the plan so far puts it. A novice is NOVICE_SLOWER throughout, wanders and
    hesitates, and pulls harder. drop_last: the last throw's tail slips out of the left's jaws as
    it backs out."""
    s = NOVICE_SLOWER if novice else 1.0
    if double_first:
        left, right = plan_double_first_throw(nodes, DOUBLE_FIRST[double_first])
    else:
        left, right, _, _ = plan_tie(nodes, [1], [+1], novice=novice)
    for k, p in enumerate(throws):
        release_tail(left, right, p, s)
        later_wrap(left, right, p, s, novice)
        take_tail_and_lay_down(left, right, p, simulate(scene_path, left, right), s, novice, drop_last and k == len(throws) - 1)
    return left, right


KNOTS = {  # on data/scenes/instrument-tie.json: (wraps per throw, senses[, novice])
    "single": ([1], [+1]),
    "single-novice": ([1], [+1], True),
}
LATER_KNOTS = {  # on data/scenes/instrument-tie-long.json: the first throw, then these SECOND_THROW sets[, novice[, drop_last[, DOUBLE_FIRST set]]]
    "square": (["square"],),
    "square-novice": (["square"], True),
    "granny": (["granny"],),
    "square-dropped": (["square"], False, True),  # the square's second throw, its tail dropped
    "surgeon": (["surgeon"], False, False, "surgeon"),  # a double first throw, then a single of the other sense
    "fls": (["surgeon", "fls-third"], False, False, "surgeon"),  # the FLS intracorporeal knot: double, single, single, alternating
    "surgeon-tangled": ([], False, False, "tangled"),  # a double first throw that tangles, and nothing more
}

if __name__ == "__main__":
    import sys
    nodes, length = resample(thread_polyline(), LINK)
    left, right, _, _ = plan_tie(nodes, [1], [+1])
    write(os.path.join("data", "scenes", "instrument-tie.json"),
          scene_json("instrument tie", nodes, length, "3-0 nylon through a 1 cm tissue bite (its nodes pinned), long end held by the right instrument, short tail free: for instrument ties", (left, right)))
    write(os.path.join("data", "scenes", "instrument-tie-stitch.json"),
          scene_json("instrument tie, stitched", nodes, length, "3-0 nylon through a 1 cm stitch in the pad (the environment's punctures hold it), long end held by the right instrument, short tail free: for instrument ties", (left, right), stitched=True))
    # The single throws on this scene; the knots of more than one throw are on the long-end scene.
    only = sys.argv[1:] or ["single", "single-novice"] + list(LATER_KNOTS)
    for knot in [k for k in only if k in KNOTS]:
        left, right, _, _ = plan_tie(nodes, *KNOTS[knot])
        write(os.path.join("data", "trajectories", f"tie-{knot}-left.json"), left.json(f"instrument tie, {knot}: left grasper"))
        write(os.path.join("data", "trajectories", f"tie-{knot}-right.json"), right.json(f"instrument tie, {knot}: right needle driver"))
    # The long-end scene: LONG_EXTRA_LONG more long end, bent towards the right trocar, a 32 mm
    # tail, and the single throw laid down with the right that much further out (PULL_RIGHT_LONG),
    # so that the long end and tail left free are what a second wrap needs.
    globals().update(LONG_SCENE)
    nodes, length = resample(thread_polyline(), LINK)
    left, right, _, _ = plan_tie(nodes, [1], [+1])
    long_scene = os.path.join("data", "scenes", "instrument-tie-long.json")
    write(long_scene,
          scene_json("instrument tie, long end", nodes, length, "3-0 nylon through a 1 cm tissue bite (its nodes pinned), an 88 mm long end held at its end by the right instrument, a 32 mm tail free: for instrument ties of more than one throw", (left, right)))
    write(os.path.join("data", "trajectories", "tie-single-long-left.json"), left.json("instrument tie on the long end, single: left grasper"))
    write(os.path.join("data", "trajectories", "tie-single-long-right.json"), right.json("instrument tie on the long end, single: right needle driver"))
    # Knots of more than one throw: each later throw is planned from the simulated state (simulate()).
    for knot in [k for k in only if k in LATER_KNOTS]:
        throws, *novice = LATER_KNOTS[knot]
        left, right = plan_later_throws(long_scene, nodes, [SECOND_THROW[t] for t in throws], *novice)
        write(os.path.join("data", "trajectories", f"tie-{knot}-left.json"), left.json(f"instrument tie on the long end, {knot}: left grasper"))
        write(os.path.join("data", "trajectories", f"tie-{knot}-right.json"), right.json(f"instrument tie on the long end, {knot}: right needle driver"))
