"""The ``tank-slosh`` command line: one entry point, one subcommand per job.

Errors in the user's input (a missing file, a bad key, an out-of-range value) end the command
with a one-line message on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from tank_slosh_ros import __version__
from tank_slosh_ros.errors import TankSloshError

__all__ = ['end_process', 'entry', 'main', 'monitor_entry', 'monitor_main']

EXIT_USAGE = 2

# Every subcommand is a module of ``tank_slosh_ros.commands`` (protocol in its docstring),
# listed in --help order.
COMMANDS = ('info', 'figures', 'simulate', 'synth', 'monitor', 'play', 'record', 'replay',
            'validate', 'calibrate', 'demo', 'compile')


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``tank-slosh`` with all subcommands."""
    parser = argparse.ArgumentParser(
        prog='tank-slosh',
        description='Rollover monitoring for partially filled tank vehicles (SI units '
                    'throughout; configuration files are ROS 2 parameter files).')
    parser.add_argument('--version', action='version', version=f'%(prog)s {__version__}')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)

    for name in COMMANDS:
        module = importlib.import_module(f'tank_slosh_ros.commands.{name}')
        command = sub.add_parser(name, help=module.HELP, description=module.DESCRIPTION)
        module.add_arguments(command)
        command.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``tank-slosh``; return the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except (TankSloshError, ValueError, OSError) as exc:
        print(f'tank-slosh {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130


def monitor_main(argv: Sequence[str] | None = None) -> int:
    """``tank-slosh monitor`` with these arguments (``sys.argv[1:]`` by default)."""
    return main(['monitor', *(sys.argv[1:] if argv is None else argv)])


def entry() -> NoReturn:
    """Console script ``tank-slosh``: ``main``, then ``end_process``."""
    end_process(main())


def monitor_entry() -> NoReturn:
    """Console script ``tank_slosh_monitor``; ``scripts/monitor`` after colcon (``ros2 run``)."""
    end_process(monitor_main())


def end_process(status: int) -> NoReturn:
    """End the process with ``status`` now, without the interpreter's teardown.

    By the time ``main`` returns a command has closed everything it opened (bags, output
    files renamed into place, process pools, Dask clients, the ROS node and context).  What
    Python would do next is free every object and module one by one: with numba, scipy and
    matplotlib loaded that took 0.2-0.6 s of every command here (0.64 s after a 600 s replay),
    longer than many a command's own work.  So logging is shut down and the standard streams
    flushed, and the process ends (``os._exit``).  The ``atexit`` handlers that are skipped
    are numba's and llvmlite's shutdown flags, matplotlib's and Pillow's caches and
    multiprocessing's join of children that have already been joined.
    """
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):   # a closed pipe or stream: nothing more can be said
            pass
    os._exit(status)


if __name__ == '__main__':
    entry()
