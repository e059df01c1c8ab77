#!/usr/bin/env python3
"""A hostile stranger on the run's domain: one attack of issue 11's list, over real DDS.

It joins no role. It listens to the run like any rclpy node may, so it copies the run id and
the episode from what it hears (the strongest stranger without DDS Security), and once the
world's state reaches --at-tick it sends its attack, well-formed and plausible:

  inquiry_future     a CoalitionInquiry of the last round + 1000
  assignment_future  a CoalitionAssignment of the last round + 1000
  assignment_flex    the next round's assignment ahead of the organizer, flexibility 4294967295
  state_future       the current WorldState with tick + 1000
  state_finished     the current WorldState with finished = true
  state_teleport     the next ticks' states with every pursuer moved one cell
  result_forged      an EpisodeResult of this run
  result_stale       (sent at once, before the run) a transient-local EpisodeResult of another
                     run, kept on offer until this peer is stopped
  moves_impersonate  moves of every pursuer and evader for the current and next ticks
  responses_impersonate  responses of every pursuer to the next inquiries
  moves_flood        --flood stale and far-future moves in every agent's name, as fast as it can

It also reads the world's rejection counters (pursuit/rejections) and reports the last one.
Prints a JSON report {"ok", "attack", "sent", "run_id", "last_tick", "counters"}; exits 0 when
the attack was sent, 1 otherwise, 2 on bad arguments.
"""

import argparse
import copy
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pursuit_ros  # noqa: E402

ATTACKS = [
    "inquiry_future", "assignment_future", "assignment_flex", "state_future", "state_finished",
    "state_teleport", "result_forged", "result_stale", "moves_impersonate",
    "responses_impersonate", "moves_flood",
]


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--namespace", default="/", help="namespace of the run (default /)")
    p.add_argument("--attack", required=True, choices=ATTACKS)
    p.add_argument("--pursuers", type=int, required=True)
    p.add_argument("--evaders", type=int, required=True)
    p.add_argument("--at-tick", type=int, default=5, help="attack once the world's state reaches it (default 5)")
    p.add_argument("--flood", type=int, default=2000, help="moves of moves_flood (default 2000)")
    p.add_argument("--settle", type=float, default=1.0, help="seconds to listen after the attack (default 1)")
    p.add_argument("--timeout", type=float, default=90.0, help="seconds to wait for the run (default 90)")
    p.add_argument("--output", default="-", help="report file (default stdout)")
    args = p.parse_args(argv)
    if args.at_tick < 1 or args.flood < 1 or args.timeout <= 0 or args.settle < 0:
        pursuit_ros.fail("--at-tick and --flood must be positive, --timeout positive, --settle not negative")
    return args


def main(argv):
    args = parse_args(argv)

    import rclpy
    from pursuit_msgs.msg import (
        CoalitionAssignment, CoalitionInquiry, EpisodeResult, InquiryResponse, Move,
    )

    rclpy.init(args=None, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    node = rclpy.create_node(f"pursuit_hostile_{os.getpid()}", start_parameter_services=False)
    table = {t["name"]: t for t in pursuit_ros.load_topics()}
    writers = {}
    heard = {}

    def writer(name):
        if name not in writers:
            t = table[name]
            writers[name] = node.create_publisher(pursuit_ros.message_class(t["type"]),
                                                  pursuit_ros.resolve(args.namespace, name),
                                                  pursuit_ros.qos_profile(t))
        return writers[name]

    def reader(name):
        t = table[name]
        heard[name] = []
        qos = pursuit_ros.qos_profile(t)
        qos.depth = max(qos.depth, 1024)
        node.create_subscription(pursuit_ros.message_class(t["type"]), pursuit_ros.resolve(args.namespace, name),
                                 heard[name].append, qos)

    for name in ["pursuit/world_state", "coalition/inquiry", "coalition/assignment", "pursuit/rejections"]:
        reader(name)
    # Writers first, so that discovery has matched them by the time the attack goes out.
    for name in ["pursuit/world_state", "pursuit/moves", "coalition/inquiry", "coalition/response",
                 "coalition/assignment", "pursuit/result"]:
        writer(name)

    report = {"ok": False, "attack": args.attack, "sent": 0}
    stop = {"now": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))

    def spin(seconds):
        until = time.monotonic() + seconds
        while not stop["now"] and time.monotonic() < until:
            rclpy.spin_once(node, timeout_sec=0.005)

    def states():
        return [s for s in heard["pursuit/world_state"] if len(s.pursuers) == args.pursuers]

    def finish(code):
        s = states()
        report["last_tick"] = max((x.tick for x in s), default=None)
        counters = heard["pursuit/rejections"]
        report["counters"] = pursuit_ros.to_jsonable(counters[-1]) if counters else None
        pursuit_ros.write_json(report, args.output)
        node.destroy_node()
        rclpy.try_shutdown()
        return code

    def send(name, msg):
        writers[name].publish(msg)
        report["sent"] += 1

    if args.attack == "result_stale":
        # An earlier run's result, offered to every late joiner until this peer stops.
        send("pursuit/result", EpisodeResult(run_id=0xDEAD, episode=0, case_name="AGRMF", iterations=1,
                                             captured_all=True, trajectory_hash="0" * 64))
        report["ok"] = True
        while not stop["now"]:
            spin(0.1)
        return finish(0)

    deadline = time.monotonic() + args.timeout
    while not stop["now"] and not any(s.tick >= args.at_tick for s in states()):
        if time.monotonic() >= deadline:
            report["error"] = f"no state of tick {args.at_tick} within {args.timeout} s"
            return finish(1)
        rclpy.spin_once(node, timeout_sec=0.01)
    # Volatile topics: a sample sent before a reader matched never reaches it. This peer's own
    # readers count as matches too.
    readers = {
        "pursuit/world_state": 1 + args.pursuers + args.evaders + 1,
        "pursuit/moves": 1,
        "coalition/inquiry": 1 + args.pursuers,
        "coalition/response": 1,
        "coalition/assignment": 1 + args.pursuers + 1,
        "pursuit/result": 1 + args.pursuers + args.evaders,
    }
    while not stop["now"] and not all(writers[n].get_subscription_count() >= k for n, k in readers.items()):
        if time.monotonic() >= deadline:
            report["error"] = f"readers not matched: { {n: w.get_subscription_count() for n, w in writers.items()} }"
            return finish(1)
        rclpy.spin_once(node, timeout_sec=0.01)
    current = max(states(), key=lambda s: s.tick)
    run_id, episode, tick = current.run_id, current.episode, current.tick
    report["run_id"] = run_id

    def last(name, cls):
        got = heard[name]
        return copy.deepcopy(got[-1]) if got else cls(run_id=run_id, episode=episode)

    def moves(for_tick, action=Move.ACTION_UP):
        out = []
        for role, count in [(Move.ROLE_PURSUER, args.pursuers), (Move.ROLE_EVADER, args.evaders)]:
            out += [Move(run_id=run_id, episode=episode, tick=for_tick, role=role, agent_id=i, action=action)
                    for i in range(count)]
        return out

    a = args.attack
    if a == "inquiry_future":
        q = last("coalition/inquiry", CoalitionInquiry)
        q.round += 1000
        q.tick = tick
        send("coalition/inquiry", q)
    elif a in ("assignment_future", "assignment_flex"):
        m = last("coalition/assignment", CoalitionAssignment)
        if a == "assignment_future":
            m.round += 1000
        else:
            m.round += 1
            m.flexibility = 4294967295
            m.flexibility_retargets = 4294967295
        m.tick, m.expires_tick = tick, tick + 10
        # Ahead of the organizer: again on every state until the settle time ends.
        for _ in range(20):
            send("coalition/assignment", m)
            spin(0.05)
    elif a == "state_future":
        s = copy.deepcopy(current)
        s.tick += 1000
        send("pursuit/world_state", s)
    elif a == "state_finished":
        s = copy.deepcopy(current)
        s.finished = True
        for _ in range(3):
            send("pursuit/world_state", s)
            spin(0.02)
    elif a == "state_teleport":
        for ahead in range(1, 6):
            s = copy.deepcopy(current)
            s.tick = tick + ahead
            for p in s.pursuers:
                p.cell.x = (p.cell.x + 1) % s.width
            send("pursuit/world_state", s)
            spin(0.01)
    elif a == "result_forged":
        send("pursuit/result", EpisodeResult(run_id=run_id, episode=episode, case_name="AGRMF", iterations=tick,
                                             captured_all=True, trajectory_hash="0" * 64))
    elif a == "moves_impersonate":
        for t in range(tick, tick + 5):
            for m in moves(t, Move.ACTION_LEFT):
                send("pursuit/moves", m)
            spin(0.01)
    elif a == "responses_impersonate":
        seen = len(heard["coalition/inquiry"])
        rounds = {q.round for q in heard["coalition/inquiry"]}
        until = time.monotonic() + 20.0
        answered = set()
        while not stop["now"] and time.monotonic() < until and len(answered) < 2:
            for q in heard["coalition/inquiry"][seen:]:
                if q.round in answered or q.round in rounds:
                    continue
                answered.add(q.round)
                for i in range(args.pursuers):
                    send("coalition/response", InquiryResponse(
                        run_id=run_id, episode=episode, round=q.round, pursuer_id=i, cell=current.pursuers[i].cell,
                        confidence=1.0, credit=1.0, pursuit_range=1.0))
            rclpy.spin_once(node, timeout_sec=0.005)
        if not answered:
            report["error"] = "no new inquiry to answer"
            return finish(1)
    elif a == "moves_flood":
        for k in range(args.flood):
            t = tick - 3 if k % 2 == 0 else tick + 1000 + k
            role = Move.ROLE_PURSUER if k % 3 else Move.ROLE_EVADER
            n = args.pursuers if role == Move.ROLE_PURSUER else args.evaders
            send("pursuit/moves", Move(run_id=run_id, episode=episode, tick=max(t, 0), role=role,
                                       agent_id=k % n, action=Move.ACTION_UP))
            if k % 200 == 0:
                rclpy.spin_once(node, timeout_sec=0)
    report["ok"] = True
    spin(args.settle)
    return finish(0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
