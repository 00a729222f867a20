"""The ``tank-slosh`` command line: one entry point, one subcommand per job.

Errors in the user's input (a missing file, a bad key, an out-of-range value) end the command
with a one-line message on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from tank_slosh_ros import __version__
from tank_slosh_ros.errors import TankSloshError

__all__ = ['main', 'monitor_main']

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
    """Console script ``tank_slosh_monitor``; ``scripts/monitor`` after colcon (``ros2 run``)."""
    return main(['monitor', *(sys.argv[1:] if argv is None else argv)])


if __name__ == '__main__':
    sys.exit(main())
