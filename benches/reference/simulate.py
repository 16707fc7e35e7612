#!/usr/bin/env python3
"""A plain Python reference of the offline simulator, the baseline of `perimeter simulate`'s
speed (docs/performance.md, "The offline simulator").

It runs what the Rust simulator runs, written as directly as Python allows and with nothing
but the standard library: the Lissajous intruder at constant speed (fixed-step RK4 on its
parameter), every defender under the saturated law (67) with its barriers (59) and (60), and
an oracle that finds each perimeter crossing and asks whether a defender of the crossed
stretch had its guard over the crossing point. It prints one JSON line with the crossings,
how many were intercepted, each crossing (time, point, side, the defender that intercepted
it) and each defender's interceptions, least barrier value and largest |u| / v_D, so that a
run can be checked against the Rust report (benches/offline.rs says to what precision).

Usage: simulate.py SCENARIO.toml PLAN.json   (PLAN.json from `perimeter plan SCENARIO --json`)
"""

import json
import math
import sys
import tomllib


def lissajous(motion):
    (a_x, a_y), (f_x, f_y) = motion["amplitude"], motion["frequency"]
    c_x, c_y = motion["center"]
    speed = motion["speed"]

    def point(theta):
        return (c_x + a_x * math.cos(f_x * theta), c_y + a_y * math.sin(f_y * theta))

    def rate(theta):
        t_x = -a_x * f_x * math.sin(f_x * theta)
        t_y = a_y * f_y * math.cos(f_y * theta)
        return speed / max(math.hypot(t_x, t_y), 1e-12)

    def step(theta, h):
        k1 = rate(theta)
        k2 = rate(theta + h / 2 * k1)
        k3 = rate(theta + h / 2 * k2)
        k4 = rate(theta + h * k3)
        return theta + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    return point, step


def arrival(x_a, p, v_a, eps):
    """The smooth arrival time (4)."""
    return (math.sqrt((x_a[0] - p[0]) ** 2 + (x_a[1] - p[1]) ** 2 + eps * eps) - eps) / v_a


def control(d, x_a, v_a, eps):
    """The law (67) on the barriers (59) and (60), saturated at the defender's top speed;
    returns it with the barriers' values."""
    (l_x, l_y), (r_x, r_y), (u_x, u_y) = d["left"], d["right"], d["unit"]
    x, y = d["position"]
    s, v_d, gamma = d["s"], d["v_d"], d["gamma"]
    h_l = arrival(x_a, (l_x, l_y), v_a, eps) - ((x - u_x * s - l_x) * u_x + (y - u_y * s - l_y) * u_y) / v_d
    h_r = arrival(x_a, (r_x, r_y), v_a, eps) - ((r_x - x - u_x * s) * u_x + (r_y - y - u_y * s) * u_y) / v_d
    u = max(v_d * (1 - gamma * h_r), 0.0) + min(0.0, -v_d * (1 - gamma * h_l))
    return min(max(u, -v_d), v_d), h_l, h_r


def crossing(p0, p1, a, b):
    """Where the step p0 -> p1 crosses the side a -> b strictly, as (fraction of the step,
    point), or None."""
    def side(p):
        return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])

    s0, s1 = side(p0), side(p1)
    if s0 * s1 >= 0:
        return None
    f = s0 / (s0 - s1)
    p = (p0[0] + f * (p1[0] - p0[0]), p0[1] + f * (p1[1] - p0[1]))
    length2 = (b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2
    along = ((p[0] - a[0]) * (b[0] - a[0]) + (p[1] - a[1]) * (b[1] - a[1])) / length2
    return (f, p) if -1e-9 <= along <= 1 + 1e-9 else None


def on_stretch(p, d):
    (l_x, l_y), (r_x, r_y) = d["left"], d["right"]
    length = math.hypot(r_x - l_x, r_y - l_y)
    along = (p[0] - l_x) * d["unit"][0] + (p[1] - l_y) * d["unit"][1]
    return -1e-9 <= along <= length + 1e-9


def main():
    scenario_path, plan_path = sys.argv[1], sys.argv[2]
    with open(scenario_path, "rb") as f:
        scenario = tomllib.load(f)
    with open(plan_path) as f:
        plan = json.load(f)
    v_a, eps = scenario["intruder"]["max_speed"], scenario["intruder"]["epsilon"]
    robots = {d["id"]: d for d in scenario["defender"]}
    defenders = []
    for a in plan["assignments"]:
        (l_x, l_y), (r_x, r_y) = a["from"], a["to"]
        length = math.hypot(r_x - l_x, r_y - l_y)
        robot = robots[a["defender"]]
        defenders.append({
            "id": a["defender"], "interceptions": 0, "min_h": math.inf, "max_u_ratio": 0.0,
            "side": a["side"], "left": (l_x, l_y), "right": (r_x, r_y),
            "unit": ((r_x - l_x) / length, (r_y - l_y) / length),
            "position": tuple(a["position"]), "gamma": a["gamma"],
            "s": robot["guard"], "v_d": robot["max_speed"],
        })
    vertices = [tuple(v) for v in scenario["perimeter"]["vertices"]]
    sides = [(vertices[k], vertices[(k + 1) % len(vertices)]) for k in range(len(vertices))]
    dt, duration = scenario["sim"]["dt"], scenario["sim"]["duration"]
    point, step = lissajous(scenario["intruder"]["motion"])
    theta = scenario["intruder"]["motion"]["theta0"]
    x_a = point(theta)
    crossings = intercepted = 0
    events = []
    for k_step in range(round(duration / dt)):
        controls = []
        for d in defenders:
            u, h_l, h_r = control(d, x_a, v_a, eps)
            d["min_h"] = min(d["min_h"], h_l, h_r)
            d["max_u_ratio"] = max(d["max_u_ratio"], abs(u) / d["v_d"])
            controls.append(u)
        before = [d["position"] for d in defenders]
        for d, u in zip(defenders, controls):
            x, y = d["position"]
            d["position"] = (x + d["unit"][0] * u * dt, y + d["unit"][1] * u * dt)
        theta = step(theta, dt)
        x_next = point(theta)
        for k, (a, b) in enumerate(sides):
            hit = crossing(x_a, x_next, a, b)
            if hit is None:
                continue
            f, p = hit
            crossings += 1
            by = None
            for d, p0 in zip(defenders, before):
                if d["side"] != k or not on_stretch(p, d):
                    continue
                x_d = (p0[0] + f * (d["position"][0] - p0[0]), p0[1] + f * (d["position"][1] - p0[1]))
                if math.hypot(p[0] - x_d[0], p[1] - x_d[1]) <= d["s"] + 1e-9:
                    intercepted += 1
                    d["interceptions"] += 1
                    by = d["id"]
                    break
            events.append({"time": (k_step + f) * dt, "point": list(p), "side": k, "defender": by})
        x_a = x_next
    print(json.dumps({
        "crossings": crossings,
        "intercepted": intercepted,
        "crossing_events": events,
        "defenders": [
            {key: d[key] for key in ("id", "interceptions", "min_h", "max_u_ratio")} for d in defenders
        ],
    }))


if __name__ == "__main__":
    main()
