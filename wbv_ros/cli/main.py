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

__all__ = ['build_parser', 'main']


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f'{self.prog}: error: {message}\n')


def build_parser() -> argparse.ArgumentParser:
    """Build the ``wbv-ros`` argument parser."""
    parser = _Parser(prog='wbv-ros', description='Whole-body-vibration monitoring: live '
                     'nodes, bag replay and analysis.')
    sub = parser.add_subparsers(dest='command', required=True, parser_class=_Parser)

    for module in _command_modules():
        module.register(sub)
    return parser


def _command_modules() -> list[Any]:
    """
    Return the subcommand modules, in the order ``wbv-ros --help`` lists them.

    Each has a ``register(sub)`` that adds its parser(s) to ``sub`` and sets ``func``.
    """
    from wbv_ros.cli import analyze, demo, diagnose, identify, model, play, simulate
    return [demo, play, analyze, diagnose, identify, model, simulate]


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
