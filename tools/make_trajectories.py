#!/usr/bin/env python3
"""Writes the scripted instrument trajectories of the thread-handling exercise
(data/trajectories/thread-handling-{expert,novice}-{left,right}.json) and of the knot-tying scene
(data/trajectories/knot-tying-{hold-left,hold-right,draw-right}.json). Run from the repository root,
after tools/make_scenes.py.

The thread hangs between two pins (data/scenes/thread-handling.json); its rest positions below come
from `lapknot simulate data/scenes/catenary.json` (the same thread). The right grasper lifts node 80
and sets it down, then the left one does the same with node 35. The expert is quick and direct; the
novice takes twice as long, wobbles, misses its first grasp and lifts far higher (pulling the thread
taut), which the assessment should see as a longer path, more movements and more force."""
import json, math, os

JAW_HALF = 0.0075                       # the jaws' centre is this far beyond the tip
PIVOT = {"left": (-0.08, 0.0, 0.12), "right": (0.08, 0.0, 0.12)}   # engine::default_mounts()
REST = {80: (0.02406, 0.0, -0.04093), 35: (-0.02796, 0.0, -0.03774)}

def tip_for(side, centre):
    p = PIVOT[side]
    d = [centre[i] - p[i] for i in range(3)]
    n = math.sqrt(sum(c * c for c in d))
    return [round(p[i] + d[i] * (n - JAW_HALF) / n, 6) for i in range(3)]

def add(a, b):
    return tuple(a[i] + b[i] for i in range(3))

def keyframes(side, plan):
    return [{"t": round(t, 3), "tip": tip_for(side, c), "jaw": j} for t, c, j in plan]

def lift(node, t0, scale, lift_height, wobble, miss):
    p = REST[node]
    up = lambda h: add(p, (0, 0, h))
    side = lambda dy, h=0.0: add(p, (0, dy, h))
    plan = [(t0, up(0.03), 1.0)]
    t = t0
    if miss:  # closes 6 mm beside the thread (out of reach), opens again
        plan += [(t + 0.8 * scale, side(0.006), 1.0), (t + 1.0 * scale, side(0.006), 0.0), (t + 1.3 * scale, side(0.006), 1.0)]
        t += 1.3 * scale
    plan += [(t + 0.8 * scale, p, 1.0), (t + 1.0 * scale, p, 0.0)]
    t += 1.0 * scale
    if wobble:
        plan += [(t + 0.4 * scale, side(wobble, 0.4 * lift_height), 0.0), (t + 0.6 * scale, side(-wobble, 0.7 * lift_height), 0.0)]
    plan += [(t + 0.8 * scale, up(lift_height), 0.0), (t + 1.4 * scale, up(0.001), 0.0), (t + 1.6 * scale, up(0.001), 1.0),
             (t + 2.2 * scale, up(0.04), 1.0)]
    return plan

def write(name, side, plan, description):
    data = {"description": description, "pivot": list(PIVOT[side]), "keyframes": keyframes(side, plan)}
    with open(os.path.join("data", "trajectories", name), "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")

for level, scale, height, wobble, miss in (("expert", 1.0, 0.025, 0.0, False), ("novice", 2.0, 0.105, 0.006, True)):
    right = lift(80, 0.0, scale, height, wobble, miss)
    left_start = right[-1][0]
    left = [(0.0, add(REST[35], (0, 0, 0.04)), 1.0)] + lift(35, left_start, scale, height, wobble, False)
    write(f"thread-handling-{level}-right.json", "right", right, f"thread handling, {level}: the right grasper lifts the thread at node 80 and sets it down")
    write(f"thread-handling-{level}-left.json", "left", left, f"thread handling, {level}: the left grasper waits, then lifts the thread at node 35 and sets it down")

# The knot-tying scene (data/scenes/knot-tying.json, written by make_scenes.py): the instruments held
# at the scene's initial poses, and the needle driver drawn back along its shaft by 15 mm over
# 1.5 s, which draws the thread through the stitch (the short tail shortens by as much).
def write_trocar(name, description, frames):
    lines = ['  "description": ' + json.dumps(description) + ',', '  "keyframes": [']
    rows = []
    for t, pose, depth in frames:
        rows.append('    {"t": %s, "trocar": {"direction": %s, "depth": %s}, "roll": %s, "jaw": %s}' % (
            json.dumps(t), json.dumps(pose["direction"]), json.dumps(round(depth, 6)), json.dumps(pose["roll"]),
            json.dumps(pose["jaw_opening"])))
    lines.append(",\n".join(rows))
    lines.append("  ]")
    with open(os.path.join("data", "trajectories", name), "w") as f:
        f.write("{\n" + "\n".join(lines) + "\n}\n")

with open(os.path.join("data", "scenes", "knot-tying.json")) as f:
    left_pose, right_pose = json.load(f)["environment"]["instruments"]
write_trocar("knot-tying-hold-left.json",
             "knot-tying scene: the left grasper held still at the scene's initial pose for 2 s, jaws half open",
             [(0.0, left_pose, left_pose["depth"]), (2.0, left_pose, left_pose["depth"])])
write_trocar("knot-tying-hold-right.json",
             "knot-tying scene: the needle driver holds the needle still at the scene's initial pose for 2 s",
             [(0.0, right_pose, right_pose["depth"]), (2.0, right_pose, right_pose["depth"])])
write_trocar("knot-tying-draw-right.json",
             "knot-tying scene: the needle driver drawn back 15 mm along its shaft over 1.5 s (10 mm/s), drawing the thread through the stitch, then held",
             [(0.0, right_pose, right_pose["depth"]), (1.5, right_pose, right_pose["depth"] - 0.015), (2.0, right_pose, right_pose["depth"] - 0.015)])
