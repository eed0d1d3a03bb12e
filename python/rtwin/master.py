"""The reference master of ``rtwin teleop serve`` (docs/teleop_serve.md).

    python -m rtwin.master --controller pff [--server 127.0.0.1:47000]
        [--sample 10] [--seed 1] [--duration 10] [--rate 1000]
        [--replay trial.csv] [--stop-sending-at S] [--out DIR]

Plays the palpation study's simulated operator and Phantom (thesis 4.6) over
UDP against a running ``rtwin teleop serve``: rtwin's JSON messages at
``--rate`` Hz, the replies' force displayed on the simulated device, the
round trip measured from the echoed send time. ``--replay`` sends a recorded
master trajectory (a trial.csv of ``teleop run`` or ``teleop serve``)
instead. The same as ``rtwin teleop master`` (one library call,
``rtwin.teleop_master``); exit status 2 for a bad option, 1 for a failure.
"""

import argparse
import sys

import rtwin


def _parser():
    p = argparse.ArgumentParser(prog="python -m rtwin.master", description=__doc__.splitlines()[0])
    p.add_argument("--controller", required=True, choices=["perr", "kff", "pff", "probe"],
                   help="the device: a Phantom for perr/kff/pff, the hand-held probe for probe")
    p.add_argument("--server", default="127.0.0.1:47000", help="UDP HOST:PORT of `rtwin teleop serve`")
    p.add_argument("--sample", default="10", help="gel sample (rod depth mm: 8, 10, 12, 14): the operator's plan")
    p.add_argument("--seed", type=int, default=1, help="the operator's seed, >= 0")
    p.add_argument("--duration", type=float, default=10.0, help="session length, s, in [1, 1200]")
    p.add_argument("--rate", type=float, default=1000.0, help="packets per second, in [10, 10000]")
    p.add_argument("--scale", type=float, default=1.0, help="motion scaling, slave m per master m, in [0.1, 10]")
    p.add_argument("--arm", default="", choices=["", "left", "right"],
                   help="the slave arm its messages name (the training box)")
    p.add_argument("--replay", default=None, help="trial.csv whose master trajectory to replay")
    p.add_argument("--stop-sending-at", type=float, default=-1.0,
                   help="fall silent at this time, s (the slave's hold); negative: never")
    p.add_argument("--answer-wait", type=float, default=0.5,
                   help="wait up to this long after each packet for its answer before the device steps, ms, "
                        "in [0, 0.9 / rate] (0: at once, with the newest reply)")
    p.add_argument("--realtime-priority", type=int, default=0,
                   help="SCHED_FIFO priority in [1, 99] (needs CAP_SYS_NICE); 0: the normal scheduler")
    p.add_argument("--out", default=None, help="folder for master.json")
    return p


# The library's argument names and this command's flags.
_FLAGS = {"rate_hz": "--rate", "replay_csv": "--replay", "stop_sending_at": "--stop-sending-at",
          "realtime_priority": "--realtime-priority", "answer_wait_ms": "--answer-wait", "duration": "--duration", "server": "--server",
          "scale": "--scale", "seed": "--seed", "sample": "--sample", "controller": "--controller"}


def _flag_message(text):
    field, sep, rest = text.partition(":")
    return f"{_FLAGS[field]}:{rest}" if sep and field in _FLAGS else text


def main(argv=None):
    a = _parser().parse_args(argv)
    if a.seed < 0:
        print("python -m rtwin.master: --seed: must be >= 0", file=sys.stderr)
        return 2
    try:
        report = rtwin.teleop_master(
            a.controller, sample=a.sample, seed=a.seed, duration=a.duration, scale=a.scale,
            server=a.server, arm=a.arm, rate_hz=a.rate, replay=a.replay, stop_sending_at=a.stop_sending_at,
            answer_wait_ms=a.answer_wait, realtime_priority=a.realtime_priority, out=a.out)
    except (ValueError, TypeError) as e:
        # The library names the argument; the flag is its CLI spelling.
        print(f"python -m rtwin.master: {_flag_message(str(e))}", file=sys.stderr)
        return 2
    except (RuntimeError, OSError, rtwin.InputError) as e:
        print(f"python -m rtwin.master: {e}", file=sys.stderr)
        return 1
    rtt = report["round_trip_ms"]
    print(f"rtwin.master: {report['sent']} packets sent, {report['replies']} replies "
          f"({report['hold_replies']} in a hold), round trip ms p50 {rtt.get('p50')} p99 {rtt.get('p99')}; "
          f"{report['overruns']} of {report['periods']} periods overran")
    return 0


if __name__ == "__main__":
    sys.exit(main())
