#!/usr/bin/env python3
"""A hostile peer: publishes bad and repeated messages into a running episode, over real DDS.

It joins no role (every node believes a role from the participant bound to it only,
docs/PROTOCOL.md "Who speaks for a role"), so every fault below is refused whatever its
content. It waits for the world's state of --after-tick (a paced run, so that it lands in the
middle), copies the run id and the episode from it into every fault, as a stranger who listens
can, and sends every fault once:

  responses  round 7 while round 0 is open; pursuer id 99; an exact copy of a real response
             (a repeat, dropped silently); NaN confidence in the stand-in pursuer's name
  moves      tick 5 while the world is at tick 0; pursuer id 99; evader id 7; role code 7;
             action code 9 in the stand-in pursuer's name; an exact copy of a real move
  states     a WorldState of tick 1 with a 7x7 grid; one with too few pursuers
  coalition  a PayoffMap whose values do not fill its window; an assignment naming pursuer 42

Then it keeps watching for --settle seconds. With --finished, the 7x7 state also claims
finished=true. The test checks the trajectory and that every node logged its refusals.

Prints a JSON report: {"ok": bool, "sent": [{"fault", "topic", "msg"}], "states_seen": [...],
"assignments_seen": N, ...}. Exit status: 0 when everything was sent and the hold was intact,
1 otherwise (the report says why), 2 on bad arguments. "stand_in" names the pursuer whose
name the faults that need one use.
"""

import argparse
import math
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--namespace", default="/", help="namespace of the run (default /)")
    p.add_argument("--pursuers", type=int, required=True, help="the scenario's pursuer count")
    p.add_argument("--evaders", type=int, required=True, help="the scenario's evader count")
    p.add_argument("--width", type=int, required=True, help="the scenario's grid width")
    p.add_argument("--height", type=int, required=True, help="the scenario's grid height")
    p.add_argument("--stand-in", type=int, required=True, metavar="ID",
                   help="the pursuer whose name some faults use")
    p.add_argument("--after-tick", type=int, default=3, help="send once the world's state reaches it (default 3)")
    p.add_argument("--settle", type=float, default=1.5,
                   help="seconds to keep watching after the faults are sent (default 1.5)")
    p.add_argument("--finished", action="store_true", help="the wrong-size state also says finished=true")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds for each wait (default 60)")
    p.add_argument("--domain", type=int, default=None, help="ROS domain id (default: ROS_DOMAIN_ID or 0)")
    p.add_argument("--output", default="-", help="report file (default stdout)")
    args = p.parse_args(argv)
    if not 0 <= args.stand_in < args.pursuers:
        pursuit_ros.fail("--stand-in must be a pursuer id of the scenario")
    if args.timeout <= 0 or args.settle < 0:
        pursuit_ros.fail("--timeout must be positive and --settle not negative")
    return args


def strict_json(value):
    """JSON has no NaN: non-finite numbers are reported as strings ("nan", "inf")."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [strict_json(v) for v in value]
    return value


class Peer:
    def __init__(self, node, namespace):
        self.node = node
        self.table = {t["name"]: t for t in pursuit_ros.load_topics()}
        self.namespace = namespace
        self.writers = {}
        self.received = {}

    def full(self, name):
        return pursuit_ros.resolve(self.namespace, name)

    def writer(self, name):
        t = self.table[name]
        self.writers[name] = self.node.create_publisher(
            pursuit_ros.message_class(t["type"]), self.full(name), pursuit_ros.qos_profile(t)
        )
        return self.writers[name]

    def reader(self, name, callback=None):
        t = self.table[name]
        self.received[name] = []

        def on_message(msg):
            self.received[name].append(msg)
            if callback:
                callback(msg)

        # Deep history: nothing this peer watches may be dropped while it is busy publishing.
        qos = pursuit_ros.qos_profile(t)
        qos.depth = max(qos.depth, 4096)
        self.node.create_subscription(pursuit_ros.message_class(t["type"]), self.full(name), on_message, qos)


def main(argv):
    args = parse_args(argv)

    import rclpy
    from pursuit_msgs.msg import (
        AgentPose, Coalition, CoalitionAssignment, EvaderStatus, GridCell, InquiryResponse, Move,
        PayoffMap, WorldState,
    )

    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    rclpy.init(args=None, domain_id=domain)
    node = rclpy.create_node(f"pursuit_inject_{os.getpid()}", start_parameter_services=False)
    peer = Peer(node, args.namespace)
    move_w = peer.writer("pursuit/moves")
    response_w = peer.writer("coalition/response")
    state_w = peer.writer("pursuit/world_state")
    map_w = peer.writer("coalition/payoff_map")
    assignment_w = peer.writer("coalition/assignment")
    # Only states that fit the scenario are the world's; this peer's own bad ones come back too.
    peer.reader("pursuit/world_state")
    peer.reader("coalition/inquiry")
    peer.reader("coalition/response")
    peer.reader("coalition/assignment")
    peer.reader("pursuit/moves")
    # Listening where a pursuer listens too, as any participant of the domain may.
    peer.reader("coalition/outcome")
    peer.reader("coalition/payoff_map")
    peer.reader("pursuit/result")

    report = {"ok": False, "stand_in": args.stand_in, "sent": []}
    stop = {"now": False}

    def request_stop(*_):
        stop["now"] = True

    signal.signal(signal.SIGTERM, request_stop)
    signal.signal(signal.SIGINT, request_stop)

    def world_states():
        return [s for s in peer.received["pursuit/world_state"] if s.width == args.width and s.height == args.height
                and len(s.pursuers) == args.pursuers]

    def spin_until(predicate, what, timeout=args.timeout, tick=None):
        deadline = time.monotonic() + timeout
        next_tick = 0.0
        while not stop["now"]:
            if predicate():
                return True
            now = time.monotonic()
            if now >= deadline:
                break
            if tick and now >= next_tick:
                tick()
                next_tick = now + 0.1
            rclpy.spin_once(node, timeout_sec=0.02)
        report["error"] = f"gave up waiting for {what}"
        return False

    def finish(code):
        report["states_seen"] = sorted({s.tick for s in world_states()})
        report["assignments_seen"] = len(peer.received["coalition/assignment"])
        pursuit_ros.write_json(report, args.output)
        node.destroy_node()
        rclpy.try_shutdown()
        return code

    if not spin_until(lambda: any(s.tick >= args.after_tick for s in world_states()),
                      f"the world's state of tick {args.after_tick}"):
        return finish(1)

    def real_response():
        return next((r for r in reversed(peer.received["coalition/response"])), None)

    def real_move():
        return next((m for m in reversed(peer.received["pursuit/moves"]) if m.role == Move.ROLE_EVADER), None)

    # Responses come at a round's tick only: a run too short to show one gets a made-up copy.
    if not spin_until(lambda: real_move(), "a real move"):
        return finish(1)

    # Volatile topics: a sample sent before a reader matched is never delivered to it. This
    # peer's own readers count as matches too (the "+ 1"s).
    readers = {
        "pursuit/moves": 1 + 1,  # the world
        "coalition/response": 1 + 1,  # the organizer
        "pursuit/world_state": 1 + args.pursuers + args.evaders + 1,
        "coalition/payoff_map": args.pursuers + 1,
        "coalition/assignment": 1 + args.pursuers + 1,  # the world and the pursuers
    }
    if not spin_until(lambda: all(peer.writers[n].get_subscription_count() >= k for n, k in readers.items()),
                      f"matched readers {readers}"):
        report["matched"] = {n: w.get_subscription_count() for n, w in peer.writers.items()}
        return finish(1)

    current = max(world_states(), key=lambda s: s.tick)

    def send(fault, topic, msg):
        if hasattr(msg, "run_id"):
            msg.run_id, msg.episode = current.run_id, current.episode
        peer.writers[topic].publish(msg)
        report["sent"].append({"fault": fault, "topic": peer.full(topic), "msg": strict_json(pursuit_ros.to_jsonable(msg))})

    cell = GridCell(x=0, y=0)

    def response(round_, pursuer_id, confidence=0.5):
        return InquiryResponse(round=round_, pursuer_id=pursuer_id, cell=cell, confidence=confidence,
                               credit=0.5, pursuit_range=5.0)

    send("response_wrong_round", "coalition/response", response(7000, 0))
    send("response_unknown_pursuer", "coalition/response", response(0, 99))
    send("response_duplicate", "coalition/response", real_response() or response(0, 0))
    send("response_malformed", "coalition/response", response(0, args.stand_in, confidence=math.nan))
    tick = current.tick

    def move(tick, role, agent_id, action=Move.ACTION_UP):
        return Move(tick=tick, role=role, agent_id=agent_id, action=action)

    send("move_wrong_tick", "pursuit/moves", move(tick + 5, Move.ROLE_PURSUER, 0))
    send("move_unknown_pursuer", "pursuit/moves", move(tick, Move.ROLE_PURSUER, 99))
    send("move_unknown_evader", "pursuit/moves", move(tick, Move.ROLE_EVADER, 7))
    send("move_unknown_role", "pursuit/moves", move(tick, 7, 0))
    send("move_bad_action", "pursuit/moves", move(tick, Move.ROLE_PURSUER, args.stand_in, action=9))
    send("move_duplicate", "pursuit/moves", real_move())

    def state(width, height, pursuers, finished=False):
        return WorldState(
            tick=tick + 1, width=width, height=height,
            pursuers=[AgentPose(id=i, cell=GridCell(x=i % width, y=0)) for i in range(pursuers)],
            evaders=[EvaderStatus(id=i, cell=GridCell(x=i % width, y=1), difficulty=2, captured=False,
                                  captured_tick=0) for i in range(args.evaders)],
            finished=finished,
        )

    send("state_wrong_size", "pursuit/world_state", state(7, 7, args.pursuers, finished=args.finished))
    send("state_wrong_counts", "pursuit/world_state", state(args.width, args.height, 2))

    send("payoff_map_wrong_size", "coalition/payoff_map",
         PayoffMap(round=0, group_id=0, pursuer_ids=list(range(args.pursuers)),
                   map_origin_x=0, map_origin_y=0, map_width=3, map_height=3, part=0, parts=1,
                   origin_x=0, origin_y=0, width=3, height=3, values=[0.0, 1.0, 2.0, 3.0]))
    send("assignment_unknown_pursuer", "coalition/assignment",
         CoalitionAssignment(round=0, tick=0, expires_tick=10, flexibility=0,
                             flexibility_retargets=0,
                             coalitions=[Coalition(group_id=0, evader_ids=[0], pursuer_ids=[42])]))

    settle_until = time.monotonic() + args.settle
    spin_until(lambda: time.monotonic() >= settle_until, "the settle time", timeout=args.settle + 1)
    report.pop("error", None)
    report["ok"] = True
    return finish(0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
