"""A tracker and robot-driver world for perimeter, in plain Python with only `eclipse-zenoh`.

It stands in for what a real site has outside the runtime, speaking only the JSON forms of
docs/protocol.md:
- the tracker: it moves the scenario's intruder (its Lissajous curve, at constant speed) and
  publishes `{"time", "position", "velocity"}` on `perimeter/{site}/intruder`;
- the robots' drivers: each defender starts at its scenario position (or its planned one, with
  `--plan`); the world moves it by the `velocity` of the defender's newest JSON command
  (`perimeter/{site}/agent/{id}/command`, from an agent started with `--command-encoding json`),
  reached at most at `--accel` m/s^2 when given (a robot that cannot change its speed at once),
  and publishes `{"time", "position"}` on `perimeter/{site}/pose/{id}`;
- the judge: every time the intruder's path crosses a side of the perimeter, the crossing is
  intercepted when a defender whose stretch holds the crossing point has it within its guard
  span, `|(x_c - x_D) . l| <= s` (l: the stretch's direction), as the project's simulator judges.
  A miss is announced when that defender's newest command carried an alarm of its own agent
  (`alarms`) or was degraded; the figures count the misses no alarm announced.

The tracker can err (`--tracker-error`: Gaussian noise of that standard deviation, m, on each
coordinate of every published position, seeded by `--seed`).

The world runs in real time, one tick every `--dt` seconds of the wall clock (each tick advances
by the time that really passed). It first holds the intruder still at its start until every
defender has sent a command (or `--ready-timeout` passes), then runs `--duration` seconds, and
prints its figures as one JSON object on stdout.
"""

import argparse
import json
import math
import random
import statistics
import sys
import threading
import time
import tomllib

import zenoh

# Tolerance (m) of the geometric tests: a point on a stretch, a guard span.
TOLERANCE = 1e-9
# Distance (m) within which a scenario's points are taken to lie on a side (as the planner).
ON_SIDE = 1e-3


class Lissajous:
    """x = c + (a_x cos(f_x θ), a_y sin(f_y θ)), travelled at constant speed."""

    def __init__(self, motion):
        self.a = motion["amplitude"]
        self.f = motion["frequency"]
        self.c = motion["center"]
        self.speed = motion["speed"]
        self.theta = motion["theta0"]

    def position(self):
        (ax, ay), (fx, fy), (cx, cy) = self.a, self.f, self.c
        return (cx + ax * math.cos(fx * self.theta), cy + ay * math.sin(fy * self.theta))

    def tangent(self, theta):
        (ax, ay), (fx, fy) = self.a, self.f
        return (-ax * fx * math.sin(fx * theta), ay * fy * math.cos(fy * theta))

    def rate(self, theta):
        """dθ/dt for the constant speed."""
        tx, ty = self.tangent(theta)
        return self.speed / max(math.hypot(tx, ty), 1e-12)

    def velocity(self):
        tx, ty = self.tangent(self.theta)
        norm = max(math.hypot(tx, ty), 1e-12)
        return (self.speed * tx / norm, self.speed * ty / norm)

    def advance(self, dt, substep=1e-3):
        """Integrates θ over dt with RK4 steps of at most `substep` seconds."""
        steps = max(1, math.ceil(dt / substep))
        h = dt / steps
        for _ in range(steps):
            k1 = self.rate(self.theta)
            k2 = self.rate(self.theta + 0.5 * h * k1)
            k3 = self.rate(self.theta + 0.5 * h * k2)
            k4 = self.rate(self.theta + h * k3)
            self.theta += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6


class Defender:
    """A robot base: it moves towards the newest command's world velocity (at once, or at most
    at `accel` m/s^2), or towards a stop when none came within the command timeout."""

    def __init__(self, spec, accel):
        self.id = spec["id"]
        self.guard = spec["guard"]
        (ax, ay), (bx, by) = spec["segment"]
        length = math.hypot(bx - ax, by - ay)
        self.start, self.length = (ax, ay), length
        self.unit = ((bx - ax) / length, (by - ay) / length)
        self.position = tuple(spec["position"])
        self.accel = accel
        self.velocity = (0.0, 0.0)  # what the robot moves at
        self.commanded = (0.0, 0.0)  # what its newest command asks
        self.command_at = None  # wall clock of the newest command
        self.commands = 0
        self.degraded = 0
        self.degraded_now = False  # its newest command was degraded
        self.alarms = []  # its agent's own alarms with its newest command
        self.raised = {}  # how many times each alarm was raised, from the commands
        self.least_h = math.inf

    def move(self, target, dt):
        """Moves for dt towards the velocity `target`: the start and end positions."""
        x, y = self.position
        if self.accel is None:
            self.velocity = target
            self.position = (x + target[0] * dt, y + target[1] * dt)
            return
        vx, vy = self.velocity
        gx, gy = target[0] - vx, target[1] - vy
        gap = math.hypot(gx, gy)
        step = self.accel * dt
        nx, ny = target if gap <= step else (vx + gx * step / gap, vy + gy * step / gap)
        # The mean of the start and end velocities: exact while it ramps for the whole tick.
        self.position = (x + 0.5 * (vx + nx) * dt, y + 0.5 * (vy + ny) * dt)
        self.velocity = (nx, ny)

    def along(self, point):
        return (point[0] - self.start[0]) * self.unit[0] + (point[1] - self.start[1]) * self.unit[1]

    def holds(self, point):
        """Whether the crossing point is on this defender's stretch."""
        off = (point[0] - self.start[0]) * self.unit[1] - (point[1] - self.start[1]) * self.unit[0]
        return abs(off) <= ON_SIDE and -TOLERANCE <= self.along(point) <= self.length + TOLERANCE

    def spans(self, point, at):
        """Whether the guard span, with the defender at `at`, contains the point."""
        offset = (point[0] - at[0]) * self.unit[0] + (point[1] - at[1]) * self.unit[1]
        return abs(offset) <= self.guard + TOLERANCE


def crossing(p0, p1, a, b):
    """The fraction of the step p0 -> p1 at which it crosses the side a -> b strictly, or None."""

    def side(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    d0, d1 = side(a, b, p0), side(a, b, p1)
    e0, e1 = side(p0, p1, a), side(p0, p1, b)
    if d0 * d1 >= 0 or e0 * e1 > 0:
        return None
    return d0 / (d0 - d1)


def placed(scenario, plan):
    """The defenders with their stretch (`segment`) and start (`position`): the scenario's, or the
    assignments of a `perimeter plan --json` report."""
    if plan is None:
        return scenario["defender"]
    guards = {d["id"]: d["guard"] for d in scenario["defender"]}
    return [
        {"id": a["defender"], "guard": guards[a["defender"]], "segment": [a["from"], a["to"]], "position": a["position"]}
        for a in plan["assignments"]
    ]


class World:
    def __init__(self, scenario, session, site, options):
        motion = scenario["intruder"]["motion"]
        if motion.get("kind") != "lissajous":
            raise SystemExit(f"world.py moves a lissajous intruder; the scenario's is {motion.get('kind')!r}")
        self.intruder = Lissajous(motion)
        vertices = scenario["perimeter"]["vertices"]
        self.sides = [(vertices[k], vertices[(k + 1) % len(vertices)]) for k in range(len(vertices))]
        self.defenders = {d["id"]: Defender(d, options.accel) for d in placed(scenario, options.plan)}
        self.tracker_error = options.tracker_error
        self.noise = random.Random(options.seed)
        command_timeout = options.command_timeout
        self.command_timeout = command_timeout
        self.moving = False  # the intruder holds still until every defender commands
        self.lock = threading.Lock()
        self.clock = 0.0  # the world's run clock, s
        self.command_ages = []
        self.published = {}  # sample time -> wall clock when it was published
        self.ignored = 0
        self.crossings = []
        # The control loop's QoS, as the project sends it (docs/protocol.md): the highest lane,
        # dropped rather than queued behind a slow subscriber.
        loop_qos = {
            "encoding": zenoh.Encoding.APPLICATION_JSON,
            "priority": zenoh.Priority.REAL_TIME,
            "congestion_control": zenoh.CongestionControl.DROP,
        }
        self.intruder_pub = session.declare_publisher(f"perimeter/{site}/intruder", **loop_qos)
        self.pose_pubs = {i: session.declare_publisher(f"perimeter/{site}/pose/{i}", **loop_qos) for i in self.defenders}
        self.subscriber = session.declare_subscriber(f"perimeter/{site}/agent/*/command", self.on_command)

    def on_command(self, sample):
        """A defender's command: its world velocity becomes the robot's, if it is JSON from the
        agent of that defender."""
        defender = str(sample.key_expr).split("/")[-2]
        try:
            if str(sample.encoding) != "application/json":
                raise ValueError(f"encoding {sample.encoding}")
            command = json.loads(sample.payload.to_bytes())
            if command["defender"] != defender:
                raise ValueError("a command for another defender")
            vx, vy = (float(v) for v in command["velocity"])
            sample_time = float(command["time"])
            alarms = [str(a) for a in command.get("alarms", [])]
            h = min(float(command["h_l"]), float(command["h_r"]))
        except (ValueError, KeyError, TypeError) as err:
            with self.lock:
                self.ignored += 1
            print(f"ignoring a command on {sample.key_expr}: {err}", file=sys.stderr)
            return
        with self.lock:
            robot = self.defenders.get(defender)
            if robot is None:
                self.ignored += 1
                return
            robot.commanded = (vx, vy)
            robot.command_at = time.monotonic()
            robot.commands += 1
            robot.degraded += bool(command.get("degraded"))
            robot.degraded_now = bool(command.get("degraded"))
            for reason in set(alarms) - set(robot.alarms):
                robot.raised[reason] = robot.raised.get(reason, 0) + 1
            robot.alarms = alarms
            robot.least_h = min(robot.least_h, h)
            sent = self.published.get(sample_time)
            if sent is not None:
                self.command_ages.append(robot.command_at - sent)

    def all_commanded(self):
        with self.lock:
            return all(d.commands > 0 for d in self.defenders.values())

    def tracked(self, position):
        """`position` as the tracker reports it: off by its error."""
        if not self.tracker_error:
            return position
        return tuple(c + self.noise.gauss(0.0, self.tracker_error) for c in position)

    def publish(self):
        x, y = self.tracked(self.intruder.position())
        with self.lock:
            t = self.clock
            poses = {i: d.position for i, d in self.defenders.items()}
            self.published[t] = time.monotonic()
            if len(self.published) > 1000:  # only recent samples are answered
                del self.published[min(self.published)]
        vx, vy = self.intruder.velocity() if self.moving else (0.0, 0.0)
        self.intruder_pub.put(json.dumps({"time": t, "position": [x, y], "velocity": [vx, vy]}))
        for i, (px, py) in poses.items():
            self.pose_pubs[i].put(json.dumps({"time": t, "position": [px, py]}))

    def step(self, dt):
        """Advances the world by dt seconds: the intruder (when moving), every robot, and judges
        what the intruder's step crossed."""
        now = time.monotonic()
        p0 = self.intruder.position()
        if self.moving:
            self.intruder.advance(dt)
        p1 = self.intruder.position()
        with self.lock:
            t0 = self.clock
            self.clock += dt
            starts = {}
            for i, d in self.defenders.items():
                fresh = d.command_at is not None and now - d.command_at <= self.command_timeout
                starts[i] = d.position
                d.move(d.commanded if fresh else (0.0, 0.0), dt)
            ends = {i: d.position for i, d in self.defenders.items()}
            # What each defender's agent had said with its newest command as the tick ran.
            said = {i: (list(d.alarms), d.degraded_now) for i, d in self.defenders.items()}
        for k, (a, b) in enumerate(self.sides):
            fraction = crossing(p0, p1, a, b)
            if fraction is not None:
                self.judge(t0 + fraction * dt, k, p0, p1, fraction, starts, ends, said)

    def judge(self, t, side, p0, p1, fraction, starts, ends, said):
        point = (p0[0] + (p1[0] - p0[0]) * fraction, p0[1] + (p1[1] - p0[1]) * fraction)
        assigned = [d for d in self.defenders.values() if d.holds(point)]
        interceptor = None
        for d in assigned:
            s, e = starts[d.id], ends[d.id]
            at = (s[0] + (e[0] - s[0]) * fraction, s[1] + (e[1] - s[1]) * fraction)
            if d.spans(point, at):
                interceptor = d.id
                break
        alarms = sorted({a for d in assigned for a in said[d.id][0]})
        degraded = any(said[d.id][1] for d in assigned)
        self.crossings.append(
            {"time": round(t, 4), "side": side, "point": [round(point[0], 4), round(point[1], 4)],
             "defender": interceptor, "covered": bool(assigned), "alarms": alarms, "degraded": degraded,
             "announced": not assigned or bool(alarms) or degraded}
        )

    def run(self, dt, duration, ready_timeout):
        deadline = time.monotonic() + ready_timeout
        last = time.monotonic()
        while not self.all_commanded():
            if time.monotonic() > deadline:
                missing = sorted(i for i, d in self.defenders.items() if d.commands == 0)
                raise SystemExit(f"no command from {', '.join(missing)} within {ready_timeout} s")
            self.publish()
            time.sleep(dt)
            now = time.monotonic()
            self.step(now - last)
            last = now
        self.moving = True
        started, ticks, late_ticks = time.monotonic(), 0, 0
        next_tick = started
        while last - started < duration:
            self.publish()
            next_tick += dt
            pause = next_tick - time.monotonic()
            if pause > 0:
                time.sleep(pause)
            else:
                late_ticks += 1
            now = time.monotonic()
            self.step(now - last)
            last, ticks = now, ticks + 1
        return self.figures(last - started, ticks, late_ticks)

    def figures(self, elapsed, ticks, late_ticks):
        with self.lock:
            ages = sorted(self.command_ages)
            misses = [c for c in self.crossings if c["defender"] is None]
            raised = {}
            for d in self.defenders.values():
                for reason, times in d.raised.items():
                    raised[reason] = raised.get(reason, 0) + times
            least_h = min(d.least_h for d in self.defenders.values())
            return {
                "duration": round(elapsed, 3),
                "ticks": ticks,
                "late_ticks": late_ticks,
                "crossings": len(self.crossings),
                "intercepted": len(self.crossings) - len(misses),
                "missed": len(misses),
                "missed_unannounced": sum(not c["announced"] for c in misses),
                "misses": misses,
                "alarms_raised": dict(sorted(raised.items())),
                "least_h": round(least_h, 4) if math.isfinite(least_h) else None,
                "commands": {i: d.commands for i, d in sorted(self.defenders.items())},
                "degraded_commands": sum(d.degraded for d in self.defenders.values()),
                "ignored_commands": self.ignored,
                "command_age_p50": round(statistics.median(ages), 4) if ages else None,
                "command_age_max": round(ages[-1], 4) if ages else None,
            }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--connect", required=True, help="router endpoint, e.g. tcp/127.0.0.1:7447")
    parser.add_argument("--scenario", required=True, help="scenario file (TOML), e.g. scenarios/paper.toml")
    parser.add_argument("--site", default="default", help="the site's key prefix")
    parser.add_argument("--dt", type=float, default=0.01, help="seconds between ticks")
    parser.add_argument("--duration", type=float, default=10.0, help="seconds the intruder moves")
    parser.add_argument("--ready-timeout", type=float, default=30.0, help="seconds to wait for every defender")
    parser.add_argument("--command-timeout", type=float, default=0.25, help="a robot stops after this long without a command")
    parser.add_argument("--accel", type=float, help="every robot changes its speed at most at this rate, m/s^2 (default: at once)")
    parser.add_argument("--tracker-error", type=float, default=0.0, help="standard deviation of the tracker's error on each coordinate, m")
    parser.add_argument("--seed", type=int, default=0, help="seed of the tracker's error")
    parser.add_argument("--plan", help="a `perimeter plan --json` report: the stretches and starts of planner-placed defenders")
    args = parser.parse_args()
    if args.accel is not None and not (math.isfinite(args.accel) and args.accel > 0):
        parser.error(f"--accel must be a positive number of m/s^2, got {args.accel}")
    if not (math.isfinite(args.tracker_error) and args.tracker_error >= 0):
        parser.error(f"--tracker-error must be at least 0 m, got {args.tracker_error}")
    with open(args.scenario, "rb") as f:
        scenario = tomllib.load(f)
    if args.plan is not None:
        with open(args.plan) as f:
            args.plan = json.load(f)

    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([args.connect]))
    config.insert_json5("scouting/multicast/enabled", "false")
    session = zenoh.open(config)
    try:
        world = World(scenario, session, args.site, args)
        print("ready", file=sys.stderr, flush=True)
        figures = world.run(args.dt, args.duration, args.ready_timeout)
    finally:
        session.close()
    print(json.dumps(figures), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
