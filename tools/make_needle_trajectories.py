#!/usr/bin/env python3
"""Writes the scripted attempts of the needle exercises of the bundled curriculum:
data/trajectories/needle-handoff-{expert,novice}-{left,right}.json and
data/trajectories/needle-pass-expert-right.json (the left grasper then holds still:
knot-tying-hold-left.json). Run from the repository root, after tools/make_scenes.py (the poses
are computed from data/scenes/needle-handoff.json and needle-pass.json).

Hand-off (the scene starts with the needle in the right needle driver): the driver advances 3 cm
along its shaft to bring the needle within the left grasper's reach; the grasper turns to
the middle of the needle's arc, comes in along its own shaft with open jaws so that the arc lies
across the jaws at mid-jaw, and closes: the needle passes to it. The right driver opens, backs off
along its shaft, comes back the same way to where it held the needle and closes: the needle passes
back. The left grasper opens and backs off. The expert does it directly; the novice takes twice as
long, wobbles on the way in (tip off to the side, roll off) and closes once too early, with the arc
still beyond its jaws.

The geometry follows physics/src/instrument.cpp and needle.cpp: the jaws open in the plane of the
shaft direction d and u = cos(roll) e1 + sin(roll) e2 with e1 = unit(z x d), e2 = d x e1; the arc
is sampled at 33 points about its centre of mass; a sample is taken by closing jaws when it lies
between them (0 <= s <= jaw length along d, within half the jaw width across). Every grasp and
miss is checked here against those rules before a file is written."""
import json, math, os

JAW_LENGTH, JAW_WIDTH, JAW_RADIUS = 0.015, 0.004, 0.001   # InstrumentGeometry defaults
GRASP_AT = 0.5 * JAW_LENGTH     # the arc is taken at mid-jaw
BACK_OFF = 0.020                # m along the shaft, before coming in and after letting go
SAMPLES = 33                    # make_needle_shape's default
PRESENT = 0.03                  # m the driver advances to present the needle to the grasper
MAX_TILT = 1.2                  # rad from the trocar axis (-z): the scripted device's workspace


def add(a, b): return [a[i] + b[i] for i in range(3)]
def sub(a, b): return [a[i] - b[i] for i in range(3)]
def mul(s, a): return [s * x for x in a]
def dot(a, b): return sum(a[i] * b[i] for i in range(3))
def cross(a, b): return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
def norm(a): return math.sqrt(dot(a, a))
def unit(a): return mul(1 / norm(a), a)


def rotate(q, v):
    """v turned by the unit quaternion q = [w, x, y, z]."""
    w, r = q[0], q[1:]
    t = mul(2, cross(r, v))
    return add(add(v, mul(w, t)), cross(r, t))


def needle_points(needle):
    """World positions of the arc's samples, swage first, tip last (needle.cpp)."""
    fraction = {"3/8": 0.375, "1/2": 0.5}[needle.get("type", "3/8")]
    arc = 2 * math.pi * fraction
    radius = needle["chord"] / (2 * math.sin(arc / 2))
    body = [[radius * math.cos(-arc / 2 + arc * k / (SAMPLES - 1)), radius * math.sin(-arc / 2 + arc * k / (SAMPLES - 1)), 0.0]
            for k in range(SAMPLES)]
    weight = [1.0 / (SAMPLES - 1)] * SAMPLES
    weight[0] = weight[-1] = 0.5 / (SAMPLES - 1)
    centroid = [sum(weight[k] * body[k][i] for k in range(SAMPLES)) for i in range(3)]
    q = needle.get("orientation", [1, 0, 0, 0])
    q = mul(1 / math.sqrt(sum(c * c for c in q)), q)
    return [add(needle["position"], rotate(q, sub(p, centroid))) for p in body]


def jaw_frame(pose):
    d = unit(pose["direction"])
    e1 = cross([0, 0, 1], d)
    e1 = unit(e1 if norm(e1) > 1e-6 else cross([1, 0, 0], d))
    e2 = cross(d, e1)
    u = add(mul(math.cos(pose["roll"]), e1), mul(math.sin(pose["roll"]), e2))
    return d, u, cross(d, u), e1, e2


def tip_of(pose):
    return add(pose["pivot"], mul(pose["depth"], unit(pose["direction"])))


def between_jaws(pose, p, opening):
    """Instrument::between_jaws for jaws at `opening`."""
    d, u, w, _, _ = jaw_frame(pose)
    r = sub(p, tip_of(pose))
    s = dot(r, d)
    if s < 0 or s > JAW_LENGTH or abs(dot(r, w)) > 0.5 * JAW_WIDTH:
        return False
    return abs(dot(r, u)) <= s * math.tan(opening * 0.52) + JAW_RADIUS


def grasp_pose(pivot, point, tangent):
    """Trocar pose holding `point` at mid-jaw on the shaft axis, the arc's tangent across the jaws."""
    d = unit(sub(point, pivot))
    across = unit(sub(tangent, mul(dot(tangent, d), d)))  # the jaws' width axis w
    u = cross(across, d)                                   # w x d = u for the frame (u, w, d)
    pose = {"pivot": pivot, "direction": d, "depth": norm(sub(point, pivot)) - GRASP_AT, "roll": 0.0}
    _, _, _, e1, e2 = jaw_frame(pose)
    pose["roll"] = math.atan2(dot(u, e2), dot(u, e1))
    return pose


def moved(pose, **changes):
    out = dict(pose)
    out.update(changes)
    return out


def sideways(pose, offset, roll_error):
    """The pose with its tip `offset` m off to the side (along the jaws' width) and its roll off."""
    _, _, w, _, _ = jaw_frame(pose)
    tip = add(tip_of(pose), mul(offset, w))
    return moved(pose, direction=unit(sub(tip, pose["pivot"])), depth=norm(sub(tip, pose["pivot"])),
                 roll=pose["roll"] + roll_error)


def write(name, description, frames):
    """frames: (t, pose, jaw). Trocar keyframes in the world frame (the loop's mounts are identity)."""
    rows = []
    for t, pose, jaw in frames:
        rows.append('    {"t": %s, "trocar": {"direction": %s, "depth": %s}, "roll": %s, "jaw": %s}' % (
            json.dumps(round(t, 3)), json.dumps([round(c, 6) for c in unit(pose["direction"])]),
            json.dumps(round(pose["depth"], 6)), json.dumps(round(pose["roll"], 6)), json.dumps(jaw)))
    with open(os.path.join("data", "trajectories", name), "w") as f:
        f.write("{\n  \"description\": " + json.dumps(description) + ",\n  \"keyframes\": [\n" + ",\n".join(rows) + "\n  ]\n}\n")


def instrument_poses(environment):
    return [{"pivot": i["pivot"], "direction": unit(i["direction"]), "depth": i["depth"], "roll": i.get("roll", 0.0),
             "jaw": i.get("jaw_opening", 0.0)} for i in environment["instruments"]]


def handoff(level, scale, wobble, miss):
    with open(os.path.join("data", "scenes", "needle-handoff.json")) as f:
        environment = json.load(f)["environment"]
    left0, right0 = instrument_poses(environment)
    # The scene has the needle high on the right, beyond the left grasper's reach (more than the
    # device's 1.2 rad from its trocar axis): the driver first presents it, further in along its
    # own shaft, which carries the needle along unturned.
    present = moved(right0, depth=right0["depth"] + PRESENT)
    arc = [add(p, mul(PRESENT, right0["direction"])) for p in needle_points(environment["needle"])]
    middle = SAMPLES // 2
    tangent = unit(sub(arc[middle + 1], arc[middle - 1]))
    take = grasp_pose(left0["pivot"], arc[middle], tangent)
    ready = moved(take, depth=take["depth"] - BACK_OFF)          # open, the arc beyond the jaws
    right_away = moved(present, depth=present["depth"] - BACK_OFF)
    assert between_jaws(take, arc[middle], 0.0), "the left grasp pose must hold the middle of the arc"
    assert not any(between_jaws(ready, p, 1.0) for p in arc), "backed off, no part of the arc is between the jaws"
    assert any(between_jaws(present, p, 0.0) for p in arc), "the right driver must hold the arc where it presents it"
    for pose in (take, ready, present, right_away):
        assert math.acos(-pose["direction"][2]) < MAX_TILT, "within the device's workspace"
    assert not any(between_jaws(right_away, p, 1.0) for p in arc), "backed off, the right driver is clear of the arc"

    right = [(0.0, right0, 0.0), (1.0 * scale, present, 0.0)]
    left = [(0.0, left0, left0["jaw"])]
    t = 1.0 * scale
    if wobble:  # in towards the arc, off to the side and rolled wrong, then corrected
        left += [(t + 0.5 * scale, sideways(ready, wobble, 0.35), 1.0), (t + 0.8 * scale, sideways(ready, -0.6 * wobble, -0.2), 1.0)]
        t += 0.8 * scale
    left += [(t + 0.5 * scale, ready, 1.0)]
    t += 0.5 * scale
    if miss:  # closes short of the arc (still beyond the jaws' ends), opens again
        short = moved(take, depth=take["depth"] - 0.6 * BACK_OFF)
        assert not any(between_jaws(short, p, 0.0) for p in arc), "the missed close must not reach the arc"
        left += [(t + 0.3 * scale, short, 1.0), (t + 0.5 * scale, short, 0.0), (t + 0.8 * scale, short, 1.0)]
        t += 0.8 * scale
    left += [(t + 0.5 * scale, take, 1.0), (t + 0.8 * scale, take, 0.0)]  # in, close: the needle is the left's
    t += 0.8 * scale
    # The right driver lets go and backs off, then comes back the same way and closes.
    right += [(t, present, 0.0), (t + 0.2 * scale, present, 1.0), (t + 0.7 * scale, right_away, 1.0)]
    t += 0.7 * scale
    if wobble:
        right += [(t + 0.4 * scale, sideways(moved(present, depth=present["depth"] - 0.5 * BACK_OFF), -wobble, 0.3), 1.0)]
        t += 0.4 * scale
    right += [(t + 0.5 * scale, present, 1.0), (t + 0.8 * scale, present, 0.0)]
    t += 0.8 * scale
    # The left grasper lets go and backs off.
    left += [(t, take, 0.0), (t + 0.2 * scale, take, 1.0), (t + 0.7 * scale, ready, 1.0)]
    t += 0.7 * scale
    right += [(t, present, 0.0)]
    write("needle-handoff-%s-left.json" % level, "needle hand-off, %s: the left grasper takes the needle from the right "
          "driver at the middle of its arc and gives it back" % level, left)
    write("needle-handoff-%s-right.json" % level, "needle hand-off, %s: the right driver lets the needle go to the left "
          "grasper, backs off, comes back and takes it again" % level, right)


handoff("expert", 1.0, 0.0, False)
handoff("novice", 2.0, 0.004, True)



# Needle pass (data/scenes/needle-pass.json): the right driver holds the needle as the scene does
# (gripped at the jaws' hinge); the left grasper stays where the scene puts it
# (knot-tying-hold-left.json). The needle's tip is to follow the needle's own circle through both
# marks, in the vertical plane through them: in at the entry mark, about 1 mm under the surface, out
# at the exit mark. The driver has four degrees of freedom (two of direction through its trocar,
# depth, roll). Its pivot is not on the circle's axis, so no driver pose sequence turns the needle
# along its own curve (that needs the pivot on the axis through the circle's centre); instead each
# pose is solved for (damped Gauss-Newton): the tip exactly on the path, the swage half of the arc
# kept 1 mm above the surface with the one degree of freedom left. The tip's path, and so where
# the punctures are, is what the assessment sees; the needle's body is carried kinematically.
# The solved poses keep the roll nearly constant (1.54 rad): with the needle held at the hinge,
# its plane at 43 degrees to the shaft, the pass is a sweep of direction and depth, not a roll. The
# closed jaws' ends dip up to 0.9 mm under the pad's surface mid-pass (instruments have no pad
# contact in the physics, so nothing feels it); asking them to stay out as well leaves no pose with
# the tip on its path. A scene that loads the needle at mid-jaw would allow a truer drive.
# The pass runs half a millimetre beside the marks: the scene's first stitch already runs through
# them, and a wire driven into that thread pushes it through its puncture (8 N on the pad in a run
# straight through the marks, against 0.9 N half a millimetre beside them).

PASS_CLEARANCE = 0.001   # m: the swage half of the arc stays this far above the pad
PASS_OFFSET = 0.0005    # m beside the marks (+y): the scene's thread already runs through them


def solve(a, b):
    """x with a x = b, by Gaussian elimination with partial pivoting (a small dense system)."""
    n = len(b)
    m = [list(a[i]) + [b[i]] for i in range(n)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(m[r][c]))
        m[c], m[p] = m[p], m[c]
        for r in range(c + 1, n):
            f = m[r][c] / m[c][c]
            for k in range(c, n + 1):
                m[r][k] -= f * m[c][k]
    x = [0.0] * n
    for r in reversed(range(n)):
        x[r] = (m[r][n] - sum(m[r][k] * x[k] for k in range(r + 1, n))) / m[r][r]
    return x


def local_arc(pose, arc):
    """The arc's samples in the jaws' frame (u, w, d about the tip): how the needle is held."""
    d, u, w, _, _ = jaw_frame(pose)
    tip = tip_of(pose)
    return [[dot(sub(p, tip), u), dot(sub(p, tip), w), dot(sub(p, tip), d)] for p in arc]


def carried(pose, held):
    d, u, w, _, _ = jaw_frame(pose)
    tip = tip_of(pose)
    return [add(tip, add(add(mul(q[0], u), mul(q[1], w)), mul(q[2], d))) for q in held]


def pose_of(x, base):
    """Parameters (two tilts of the direction about base's, depth, roll) to a trocar pose."""
    d0 = base["direction"]
    p1 = unit(cross(d0, [0, 0, 1]))
    p2 = cross(d0, p1)
    return {"pivot": base["pivot"], "direction": unit(add(d0, add(mul(x[0], p1), mul(x[1], p2)))), "depth": x[2],
            "roll": x[3], "jaw": 0.0}


def pass_residual(x, base, held, target, pad_top):
    arc = carried(pose_of(x, base), held)
    r = mul(1e4, sub(arc[-1], target))   # in 0.1 mm: the tip on its path
    r += [3e3 * max(0.0, pad_top + PASS_CLEARANCE - p[2]) for p in arc[:SAMPLES // 2 + 1]]
    return r


def fit_pose(x, base, held, target, pad_top):
    for _ in range(80):
        r = pass_residual(x, base, held, target, pad_top)
        jac = []
        for k in range(4):
            xp = list(x)
            xp[k] += 1e-7
            jac.append([(a - b) / 1e-7 for a, b in zip(pass_residual(xp, base, held, target, pad_top), r)])
        jtj = [[sum(jac[i][m] * jac[j][m] for m in range(len(r))) + (1e-3 if i == j else 0.0) for j in range(4)] for i in range(4)]
        jtr = [-sum(jac[i][m] * r[m] for m in range(len(r))) for i in range(4)]
        step = solve(jtj, jtr)
        x = [x[i] + step[i] for i in range(4)]
        if max(abs(s) for s in step) < 1e-11:
            break
    return x, pass_residual(x, base, held, target, pad_top)


def needle_pass():
    with open(os.path.join("data", "scenes", "needle-pass.json")) as f:
        environment = json.load(f)["environment"]
    _, right0 = instrument_poses(environment)
    held = local_arc(right0, needle_points(environment["needle"]))
    pad = environment["pad"]
    pad_top = pad["centre"][2] + 0.5 * pad["size"][2]
    entry, exit_mark = pad["marks"]
    fraction = {"3/8": 0.375, "1/2": 0.5}[environment["needle"].get("type", "3/8")]
    radius = environment["needle"]["chord"] / (2 * math.sin(math.pi * fraction))
    along = unit(sub(exit_mark, entry))
    half = 0.5 * math.dist(entry, exit_mark)
    centre = add(mul(0.5, add(entry, exit_mark)), [0.0, PASS_OFFSET, math.sqrt(radius * radius - half * half)])
    bite = math.asin(half / radius)   # the angle from the downward vertical to either mark

    def on_circle(angle):
        return add(centre, add(mul(radius * math.sin(angle), along), [0.0, 0.0, -radius * math.cos(angle)]))

    # A pose to start from: the best of a few rolls and depths, for the tip above the entry mark.
    start = -bite - 0.4
    above = add(on_circle(start), [0.0, 0.0, 0.008])
    tries = [fit_pose([0.0, 0.0, depth, roll * math.pi / 6], right0, held, above, pad_top)
             for roll in range(-6, 6) for depth in (0.12, 0.15, 0.18)]
    x, _ = min(tries, key=lambda xr: sum(c * c for c in xr[1]))
    frames = [(0.0, right0, 0.0)]
    poses = []
    x, r = fit_pose(x, right0, held, above, pad_top)
    poses.append((x, r, above))
    steps = 24
    for k in range(steps + 1):
        angle = start + (2 * bite + 0.9) * k / steps
        x, r = fit_pose(x, right0, held, on_circle(angle), pad_top)
        poses.append((x, r, on_circle(angle)))
    for x, r, target in poses:
        pose = pose_of(x, right0)
        tip = carried(pose, held)[-1]
        assert math.dist(tip, target) < 1e-5, "the needle's tip on its path within 10 um"
        assert min(p[2] for p in carried(pose, held)[:SAMPLES // 2 + 1]) > pad_top + 0.5 * PASS_CLEARANCE
        assert math.acos(-pose["direction"][2]) < MAX_TILT, "within the device's workspace"
    frames.append((1.5, pose_of(poses[0][0], right0), 0.0))
    for k, (x, _, _) in enumerate(poses[1:]):
        frames.append((2.0 + 2.0 * k / steps, pose_of(x, right0), 0.0))
    write("needle-pass-expert-right.json", "needle pass, expert: the right driver brings the needle over the entry "
          "mark and drives its tip along the needle's own circle in at the entry mark and out at the exit mark", frames)


needle_pass()
