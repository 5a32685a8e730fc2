# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ``wbv-ros`` command line.

Every subcommand exits 0 on success and 2 on bad input with one line naming the problem;
outputs are written atomically.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Any, NoReturn, Sequence

from wbv_ros.core.errors import WbvError


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f'{self.prog}: error: {message}\n')


def cmd_play(args: argparse.Namespace) -> int:
    """Publish a bag into the live graph."""
    from wbv_ros.nodes.player import play
    return play(args)


def cmd_demo(args: argparse.Namespace) -> int:
    """Run the live graph on the simulated rig and print what a user would look at."""
    from wbv_ros.nodes.demo import run_demo
    return run_demo(args)


def build_parser() -> argparse.ArgumentParser:
    """The ``wbv-ros`` argument parser."""
    parser = _Parser(prog='wbv-ros', description='Whole-body-vibration monitoring: live '
                     'nodes, bag replay and analysis.')
    sub = parser.add_subparsers(dest='command', required=True, parser_class=_Parser)

    p = sub.add_parser('demo', help='live node graph on a simulated rig, with a summary')
    p.add_argument('--duration', type=float, default=40.0, help='run time [s] (default 40)')
    p.add_argument('--speed', type=float, default=3.0,
                   help='rig time per wall time (default 3: 120 s of data in 40 s)')
    p.add_argument('--domain-id', type=int, default=None, help='ROS_DOMAIN_ID to use')
    p.add_argument('--json', type=Path, help='write the summary as JSON')
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser('play', help='publish a bag into the live graph (with /clock)')
    p.add_argument('bag', metavar='BAG')
    p.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1)')
    p.add_argument('--loop', action='store_true', help='play again and again')
    p.add_argument('--remap', action='append', default=[], metavar='FROM=TO',
                   help='publish bag topic FROM on TO; repeatable')
    p.add_argument('--wait-subscribers', type=float, default=0.0, metavar='S',
                   help='wait up to S seconds for every topic to have a subscriber')
    p.add_argument('--clock-hz', type=float, default=100.0, help='/clock rate (0: none)')
    p.add_argument('--reliable', action='store_true',
                   help='reliable QoS (default best effort, like sensor drivers)')
    from wbv_ros.offline.cmd_analyze import namespace_arg
    p.add_argument('--namespace', default='/wbv', type=namespace_arg, metavar='NS',
                   help='namespace the bag was recorded under (default /wbv): its topics '
                        "are published relative to the player's namespace, /wbv unless "
                        'moved by a trailing --ros-args -r __ns:=/rig2')
    p.set_defaults(func=cmd_play)

    for module in _command_modules():
        module.register(sub)
    return parser


def _command_modules() -> list[Any]:
    """
    Further subcommands: every ``wbv_ros.offline.cmd_*`` module with a ``register(sub)``.

    ``register`` adds its parser(s) to ``sub`` and sets ``func``; a module may also replace a
    parser registered above by the same name (``simulate`` of catalog models, say).
    """
    import importlib
    import pkgutil

    import wbv_ros.offline as pkg
    names = sorted(m.name for m in pkgutil.iter_modules(pkg.__path__)
                   if m.name.startswith('cmd_'))
    return [importlib.import_module(f'wbv_ros.offline.{n}') for n in names]


# Output options per command beyond --json (a file) and --report (a directory).
_OUTPUT_FILES = {'identify': ('out',)}
_OUTPUT_PARENTS = {'simulate': ('out',)}  # a bag directory: its parent must be writable


def _check_outputs(args: argparse.Namespace) -> None:
    """
    Check every output path of the command before any work is done.

    A bad last path must not leave the first outputs written (a partial set of results).
    """
    from wbv_ros.core.files import check_outputs
    cmd = args.command
    files = [getattr(args, 'json', None)] + [getattr(args, a, None)
                                             for a in _OUTPUT_FILES.get(cmd, ())]
    dirs = [getattr(args, 'report', None)] + [Path(getattr(args, a)).parent
                                              for a in _OUTPUT_PARENTS.get(cmd, ())
                                              if getattr(args, a, None) is not None]
    check_outputs(files, dirs)


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of ``wbv-ros``."""
    from wbv_ros.offline import progress, report
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    # ROS arguments after --ros-args go to rclpy (wbv-ros play BAG --ros-args -r __ns:=/x).
    ros_args = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    args = parser.parse_args(argv[:len(argv) - len(ros_args)])
    if ros_args and args.command != 'play':
        parser.error(f'{args.command} takes no --ros-args')
    args.ros_args = ros_args
    report.set_command_line(argv)
    progress.set_quiet(bool(getattr(args, 'quiet', False)))
    if str(getattr(args, 'json', '')) == '-':
        # JSON goes to stdout (write_json uses sys.__stdout__); human text to stderr.
        sys.stdout = sys.stderr
    try:
        _check_outputs(args)
        code = args.func(args)
    except WbvError as err:
        msg = str(err).splitlines()[0] if str(err) else type(err).__name__
        print(f'wbv-ros {args.command}: error: {msg}', file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        code = 130
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        code = 0
    sys.exit(code)


if __name__ == '__main__':
    main()
