#!/usr/bin/python3
"""Perturbed variants of the paper's worlds for the generalisation study,
written as world files (etc/worlds/README.md format).

  corridor WIDTH_M TURN_DEG   a corridor of that width with a right turn of
                              that angle (the base world is 1.6 m, 90 deg)
  obstacle DX_M DY_M RADIUS_M the obstacle world with the obstacle moved by
                              (dx, dy) and of that radius (base 0, 0, 0.4)
  figure8 SPACING_M MARGIN_M  the figure-8 (two obstacles, r 0.4 m, loops of
                              radius 1.1 m) with the obstacles SPACING_M apart
                              and the walls MARGIN_M beyond the loops (4 and
                              1.4 give the base world's room, obstacles, loops
                              and legs, with denser waypoints)

usage: perturb_world.py corridor 1.2 90 -o FILE.json
       perturb_world.py obstacle 0.5 0 0.4 -o FILE.json
       perturb_world.py figure8 8 3.9 --name figure8-open -o etc/worlds/figure8-open.json
"""
import argparse
import json
import math
import sys


def fail(message):
    print(f"perturb_world.py: {message}", file=sys.stderr)
    sys.exit(2)


def r3(v):
    return round(v, 3)


def corridor(width, turn_deg):
    """Leg 1 runs north along x = width/2 from y = 0; the inner corner is at
    y = 3.4 as in the base world; leg 2 leaves the corner turning right by
    turn_deg and is 5.4 m long to the goal (open at its far end)."""
    if not 0.9 <= width <= 3.0:
        fail(f"corridor width {width} m: must be in [0.9, 3.0] (the robot is 0.5 m wide)")
    if not 30 <= turn_deg <= 150:
        fail(f"turn angle {turn_deg} deg: must be in [30, 150]")
    h = width / 2
    c = (h, 3.4 + h)                       # corner of the centreline
    u1 = (0.0, 1.0)
    phi = math.radians(90 - turn_deg)      # direction of leg 2
    u2 = (math.cos(phi), math.sin(phi))
    n1 = (u1[1], -u1[0])                   # right-hand normals
    n2 = (u2[1], -u2[0])
    leg2 = 6.7                              # walls run this far along leg 2

    def miter(d):
        k = d / (1 + n1[0] * n2[0] + n1[1] * n2[1])
        return (c[0] + k * (n1[0] + n2[0]), c[1] + k * (n1[1] + n2[1]))

    walls = []
    for d in (h, -h):                       # right (inner) wall, left (outer) wall
        a = (d * n1[0] + h, 0.0)
        m = miter(d)
        e = (c[0] + leg2 * u2[0] + d * n2[0], c[1] + leg2 * u2[1] + d * n2[1])
        walls += [[r3(a[0]), r3(a[1]), r3(m[0]), r3(m[1])], [r3(m[0]), r3(m[1]), r3(e[0]), r3(e[1])]]
    walls.append([0.0, 0.0, r3(width), 0.0])  # closed end behind the starts

    # Route: up leg 1, a circular fillet of radius 0.8 (min with what fits), down leg 2.
    radius = 0.8
    t = radius * math.tan(math.radians(turn_deg) / 2)
    t = min(t, 3.0)
    radius = t / math.tan(math.radians(turn_deg) / 2)
    route = [[r3(h), 0.8]]
    for y in (2.0, 3.0):
        if y < c[1] - t - 0.1:
            route.append([r3(h), y])
    p1 = (c[0], c[1] - t)
    centre = (p1[0] + radius * n1[0], p1[1] + radius * n1[1])
    a0 = math.atan2(p1[1] - centre[1], p1[0] - centre[0])
    for i in range(0, 5):
        a = a0 - math.radians(turn_deg) * i / 4
        route.append([r3(centre[0] + radius * math.cos(a)), r3(centre[1] + radius * math.sin(a))])
    p2 = (c[0] + t * u2[0], c[1] + t * u2[1])
    end = 5.4
    s = t + 0.9
    while s < end:
        route.append([r3(c[0] + s * u2[0]), r3(c[1] + s * u2[1])])
        s += 1.0
    goal = (c[0] + end * u2[0], c[1] + end * u2[1])
    route.append([r3(goal[0]), r3(goal[1])])
    _ = p2
    off = min(0.25, h - 0.3)
    starts = [[r3(h), 0.6, 90], [r3(h - off), 0.8, 90], [r3(h + off), 0.8, 90], [r3(h), 1.0, 75], [r3(h), 1.0, 105]]
    return {"name": f"corridor-w{width:g}-t{turn_deg:g}", "walls": walls, "circles": [], "starts": starts,
            "route": route, "goal": [r3(goal[0]), r3(goal[1]), 0.4], "laps": 1}


def obstacle(dx, dy, radius):
    """The base obstacle world (7.5 x 4 m room, obstacle at (3.5, 2), r 0.4)
    with the obstacle moved and resized; the route bulge around it keeps
    0.65 m of clearance above the obstacle's top."""
    cx, cy = 3.5 + dx, 2.0 + dy
    if not (0.15 <= radius <= 0.8):
        fail(f"obstacle radius {radius} m: must be in [0.15, 0.8]")
    if not (2.2 <= cx <= 5.3) or not (1.2 <= cy <= 2.5):
        fail(f"obstacle centre ({cx}, {cy}): too close to the walls or the starts")
    top = cy + radius + 0.65
    if top > 3.6:
        fail(f"obstacle at y {cy} with radius {radius}: no room to pass above it")
    bulge = top - 2.0
    base = [(1.8, 0.0), (2.5, 0.45), (3.0, 0.9), (3.5, 1.05), (4.0, 0.9), (4.5, 0.45), (5.2, 0.0)]
    route = [[0.8, 2.0]]
    for x, b in base:
        route.append([r3(x + dx), r3(2.0 + b * bulge / 1.05)])
    route.append([6.5, 2.0])
    return {"name": f"obstacle-dx{dx:g}-dy{dy:g}-r{radius:g}",
            "walls": [[0, 0, 7.5, 0], [7.5, 0, 7.5, 4], [7.5, 4, 0, 4], [0, 4, 0, 0]],
            "circles": [[r3(cx), r3(cy), r3(radius)]],
            "starts": [[0.8, 2.0, 0], [0.8, 1.6, 0], [0.8, 2.4, 0], [0.8, 2.0, 15], [0.8, 2.0, -15]],
            "route": route, "goal": [6.5, 2.0, 0.4], "laps": 1}


def figure8(spacing, margin):
    """The figure-8 of etc/worlds/figure8.json drawn again: obstacles (r 0.4)
    `spacing` apart on a horizontal line, the route loops round each at radius
    1.1 m, clockwise round the right one and counter-clockwise round the left,
    and its straight legs are the tangents from the crossing midway between
    them. The room's walls stand `margin` beyond the loops on every side.
    With spacing 8 and margin 3.9 nothing but the obstacle being circled is
    within the sonars' 3 m when a loop must be left (etc/worlds/README.md,
    figure8-open)."""
    loop = 1.1
    if not 2 * loop + 1.0 <= spacing <= 20:
        fail(f"obstacle spacing {spacing} m: must be in [{2 * loop + 1.0:g}, 20] (the loops must not touch)")
    if not 0.8 <= margin <= 10:
        fail(f"wall margin {margin} m: must be in [0.8, 10]")
    d = spacing / 2
    width, height = 2 * (d + loop + margin), 2 * (loop + margin)
    cx, cy = width / 2, height / 2
    alpha = math.asin(loop / d)              # a leg's angle to the line of the obstacles
    leg = math.sqrt(d * d - loop * loop)
    route = [[r3(cx), r3(cy)]]

    def straight(a, b):                      # waypoints about every 0.8 m, a excluded
        n = max(1, math.ceil(math.dist(a, b) / 0.8))
        for i in range(1, n + 1):
            route.append([r3(a[0] + (b[0] - a[0]) * i / n), r3(a[1] + (b[1] - a[1]) * i / n)])

    def arc(o, a0, sweep):                   # every 10 degrees at most, start excluded
        n = max(1, math.ceil(abs(math.degrees(sweep)) / 10))
        for i in range(1, n + 1):
            a = a0 + sweep * i / n
            route.append([r3(o[0] + loop * math.cos(a)), r3(o[1] + loop * math.sin(a))])

    for side in (1, -1):                     # right loop clockwise, then left loop counter-clockwise
        o = (cx + side * d, cy)
        t_out = (cx + side * leg * math.cos(alpha), cy + leg * math.sin(alpha))
        t_back = (t_out[0], cy - (t_out[1] - cy))
        straight((cx, cy), t_out)
        a_out = math.atan2(t_out[1] - o[1], t_out[0] - o[0])
        a_back = math.atan2(t_back[1] - o[1], t_back[0] - o[0])
        # Round the far side: clockwise (negative sweep) on the right.
        sweep = (a_back - a_out) % (2 * math.pi) if side < 0 else -((a_out - a_back) % (2 * math.pi))
        arc(o, a_out, sweep)
        straight(t_back, (cx, cy))
    heading = math.degrees(alpha)
    back = (cx - 0.7 * math.cos(alpha), cy - 0.7 * math.sin(alpha))
    starts = [[r3(cx), r3(cy), r3(heading)], [r3(cx + d + loop), r3(cy), -90], [r3(cx - d - loop), r3(cy), -90],
              [r3(back[0]), r3(back[1]), r3(heading)]]
    walls = [[0, 0, r3(width), 0], [r3(width), 0, r3(width), r3(height)], [r3(width), r3(height), 0, r3(height)],
             [0, r3(height), 0, 0]]
    return {"name": f"figure8-d{spacing:g}-m{margin:g}", "walls": walls,
            "circles": [[r3(cx - d), r3(cy), 0.4], [r3(cx + d), r3(cy), 0.4]], "starts": starts,
            "route": route, "goal": [r3(cx), r3(cy), 0.4], "laps": 1}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kind", choices=["corridor", "obstacle", "figure8"])
    ap.add_argument("values", nargs="+", type=float)
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--name", help="the world's name (default: the kind and values)")
    args = ap.parse_args()
    if args.kind == "corridor":
        if len(args.values) != 2:
            fail("corridor needs WIDTH_M TURN_DEG")
        world = corridor(*args.values)
    elif args.kind == "figure8":
        if len(args.values) != 2:
            fail("figure8 needs SPACING_M MARGIN_M")
        world = figure8(*args.values)
    else:
        if len(args.values) != 3:
            fail("obstacle needs DX_M DY_M RADIUS_M")
        world = obstacle(*args.values)
    if args.name:
        world["name"] = args.name
    with open(args.output, "w") as f:
        json.dump(world, f, indent=1)
        f.write("\n")
    print(args.output)


if __name__ == "__main__":
    main()
