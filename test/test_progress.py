# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Progress bars: drawn on a terminal (stderr a pseudo-terminal), silent without one or with
``--quiet``; every command ends with the paths it wrote.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import pty
import select
import struct
import subprocess
import sys
import termios

from wbv_ros.offline import progress

REPO = Path(__file__).resolve().parents[1]
BAG = REPO / 'bags' / 'rig_head_mcap'


def _analyze(tmp: Path, *extra: str, tty: bool) -> tuple[int, str, str]:
    """Run ``wbv-ros analyze`` on the sample bag; stderr on a pty when ``tty``."""
    env = dict(os.environ, PYTHONPATH=str(REPO), MPLBACKEND='Agg', COLUMNS='100')
    argv = [sys.executable, '-m', 'wbv_ros.cli', 'analyze', str(BAG), '--nperseg',
            '256', '--json', str(tmp / 'a.json'), *extra]
    if not tty:
        r = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=120)
        return r.returncode, r.stdout, r.stderr
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack('HHHH', 24, 100, 0, 0))
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=slave,
                            stdin=subprocess.DEVNULL)
    os.close(slave)
    err = b''
    while True:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # EIO: the child closed its end
                chunk = b''
            if not chunk and proc.poll() is not None:
                break
            err += chunk
        elif proc.poll() is not None:
            break
    out = proc.stdout.read().decode() if proc.stdout else ''
    proc.wait(timeout=60)
    os.close(master)
    return proc.returncode, out, err.decode(errors='replace')


def test_bar_on_a_terminal_and_the_paths_written(tmp_path: Path) -> None:
    code, out, err = _analyze(tmp_path, tty=True)
    assert code == 0, err
    # tqdm's bar: the step, a percentage and the rate, redrawn with carriage returns
    assert f'reading {BAG.name}' in err and '%|' in err and '\r' in err
    assert f'wrote {tmp_path / "a.json"}' in out.splitlines()


def test_no_bar_without_a_terminal_or_with_quiet(tmp_path: Path) -> None:
    code, out, err = _analyze(tmp_path, tty=False)
    assert code == 0, err
    assert '%|' not in err and 'reading' not in err
    assert out.splitlines()[-1] == f'wrote {tmp_path / "a.json"}'
    code, out, err = _analyze(tmp_path, '--quiet', tty=True)
    assert code == 0, err
    assert '%|' not in err and 'reading' not in err and out == ''
    assert (tmp_path / 'a.json').stat().st_size > 0


def test_steps_and_bar_are_off_here(capsys) -> None:  # type: ignore[no-untyped-def]
    # under pytest stderr is captured (no terminal): no bar, no callback into core loops
    assert not progress.enabled()
    with progress.Steps('fit') as steps:
        assert steps.callback is None
    assert list(progress.bar(range(3), 'x')) == [0, 1, 2]
    assert capsys.readouterr().err == ''
