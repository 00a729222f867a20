"""``tank-slosh play``: publish a bag's messages onto live ROS 2 topics with their timing."""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

HELP = 'publish a bag onto live topics with its original timing'
DESCRIPTION = (
    'Publish the messages of a ROS 2 bag (sqlite3 or MCAP) or a ROS 1 bag onto live ROS 2 '
    'topics at their recorded log times, like `ros2 bag play`: the recorded CDR bytes are '
    'published unchanged (ROS 1 bags converted), with the QoS the recording offered. Timing '
    'follows the monotonic clock from the start (absolute deadlines, no accumulated drift). '
    'Topics whose recorded type differs from the installed one are skipped with the reason. '
    'Ctrl-C or SIGTERM stop it cleanly. ROS settings come from the environment '
    '(ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE).')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``tank-slosh play``."""
    parser.add_argument('bag', type=Path, metavar='BAG',
                        help='ROS 2 bag folder, or ROS 1 .bag file')
    parser.add_argument('--rate', type=float, default=1.0, metavar='R',
                        help='speed factor (default 1.0: as recorded; 2.0 twice as fast)')
    parser.add_argument('--loop', action='store_true',
                        help='start again after the last message, until stopped')
    parser.add_argument('--clock', type=float, nargs='?', const=100.0, metavar='HZ',
                        help='publish rosgraph_msgs/Clock on /clock with the bag time, at HZ '
                             'of bag time (default 100 Hz when given without a value)')
    parser.add_argument('--remap', nargs='+', action='extend', default=[],
                        metavar='FROM:=TO', help='publish bag topic FROM as TO (repeatable)')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='S',
                        help='skip the first S seconds of the bag (default 0)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='publish only these bag topics (default: all)')
    parser.add_argument('--wait-for', nargs='+', action='extend', default=[], metavar='TOPIC',
                        help='wait until these published topics have a subscriber before '
                             'playing')
    parser.add_argument('--wait-timeout', type=float, default=10.0, metavar='S',
                        help='longest wait for --wait-for, s (default 10); then exit 2')
    parser.add_argument('--delay', type=float, default=0.0, metavar='S',
                        help='pause S s after --wait-for, before the first message, so that '
                             'subscribers that appear with the publishers (tank-slosh record) '
                             'are matched (default 0; ros2 bag play --delay)')
    parser.add_argument('--quiet', action='store_true', help='print only errors')


@contextlib.contextmanager
def stop_on_signals() -> Iterator[threading.Event]:
    """An event set by SIGINT or SIGTERM while inside the block (handlers restored after)."""
    stop = threading.Event()
    signals = [signal.SIGINT, signal.SIGTERM]
    old = {s: signal.signal(s, lambda *_: stop.set()) for s in signals}
    try:
        yield stop
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def _ms(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return 1e3 * ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def run(args: argparse.Namespace) -> int:
    """Play the bag; exit 0 at its end or on SIGINT/SIGTERM."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    from tank_slosh_ros.playback.player import Player, PlayOptions
    from tank_slosh_ros.playback.source import BagSource, parse_remaps

    options = PlayOptions(rate=args.rate, loop=args.loop, clock_hz=args.clock,
                          start_offset=args.start_offset, wait_for=args.wait_for,
                          wait_timeout=args.wait_timeout, delay=args.delay)
    remap = parse_remaps(args.remap)
    say = (lambda *_a, **_k: None) if args.quiet else print
    with BagSource(args.bag, topics=args.topics, remap=remap) as source, \
            stop_on_signals() as stop:
        context = Context()
        rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
        try:
            player = Player(source, options=options, context=context)
            try:
                for topic, why in source.skipped + player.skipped:
                    print(f'tank-slosh play: skipping {topic}: {why}', file=sys.stderr)
                say(f'playing {args.bag} ({source.duration:.3f} s) at rate {args.rate:g}'
                    f'{", looped" if args.loop else ""}'
                    f'{f", /clock at {args.clock:g} Hz" if args.clock else ""}:')
                for plan in source.plans:
                    to = '' if plan.topic == plan.bag_topic else f' -> {plan.topic}'
                    say(f'  {plan.bag_topic}{to}  {plan.msgtype}  x{plan.count}')
                sys.stdout.flush()
                stats = player.run(stop)
            finally:
                player.close()
        finally:
            rclpy.try_shutdown(context=context)
    late = stats.lateness()
    total = sum(stats.published.values())
    timing = (f'; lateness median {_ms(late, 0.5):.3f} ms, p99 {_ms(late, 0.99):.3f} ms, '
              f'max {1e3 * max(late):.3f} ms') if late else ''
    say(f'{"stopped" if stats.interrupted else "done"}: {total} messages'
        f'{f" and {stats.clock_ticks} clock ticks" if stats.clock_ticks else ""} in '
        f'{stats.wall_time:.3f} s{timing}')
    return 0
