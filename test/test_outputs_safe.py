# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Output paths never destroy what is there: devices, FIFOs, symlinks, non-bags (issue 13)."""

from __future__ import annotations

import errno
import os
from pathlib import Path
import stat
import subprocess
import sys

import pytest

from conftest import REPO
from wbv_ros.core.errors import OutputError
from wbv_ros.core.files import atomic_write, atomic_write_text, check_output_file

BAG = REPO / 'bags' / 'rig_head_mcap'


def wbv(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', 'wbv_ros.cli', *args],
                          capture_output=True, text=True, timeout=timeout)


def one_line_exit_2(r: subprocess.CompletedProcess[str], *words: str) -> None:
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in r.stderr, r.stderr
    for w in words:
        assert w in lines[0], lines[0]


def test_fifo_symlink_and_directory_outputs_are_refused(tmp_path):
    fifo = tmp_path / 'fifo'
    os.mkfifo(fifo)
    target = tmp_path / 'target.json'
    target.write_text('keep me')
    link = tmp_path / 'link.json'
    link.symlink_to(target)
    for out, word in ((fifo, 'FIFO'), (link, 'symbolic link'), (tmp_path, 'directory')):
        r = wbv('analyze', str(BAG), '--json', str(out), '--quiet')
        one_line_exit_2(r, word)
    assert stat.S_ISFIFO(fifo.lstat().st_mode)
    assert link.is_symlink() and target.read_text() == 'keep me'


def test_all_outputs_checked_before_any_is_written(tmp_path):
    afile = tmp_path / 'afile'
    afile.write_text('x')
    ok = tmp_path / 'ok.json'
    r = wbv('analyze', str(BAG), '--json', str(ok), '--report', str(afile / 'sub'), '--quiet')
    one_line_exit_2(r, 'not a directory')
    assert not ok.exists() and afile.read_text() == 'x'


def test_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    out = tmp_path / 'r.json'
    out.write_text('old')

    def full(p: Path) -> None:
        p.write_text('partial')
        raise OSError(errno.ENOSPC, 'No space left on device')

    with pytest.raises(OutputError, match='No space left'):
        atomic_write(out, full)
    assert out.read_text() == 'old'
    assert [p.name for p in tmp_path.iterdir()] == ['r.json']


def test_outputs_get_the_users_umask(tmp_path):
    old = os.umask(0o027)
    try:
        p = atomic_write_text(tmp_path / 'a.txt', 'hello')
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == 0o640


def test_model_file_mode_follows_umask(tmp_path):
    from wbv_ros.core.models import build_model
    from wbv_ros.core.models.modelfile import save_model_file
    old = os.umask(0o022)
    try:
        save_model_file(build_model('seated_headneck_1dof_passive'), tmp_path / 'm.yaml')
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / 'm.yaml').stat().st_mode) == 0o644


def test_check_output_file_names_a_device():
    if not stat.S_ISCHR(os.stat('/dev/null').st_mode):
        pytest.skip('/dev/null is not a character device here')
    # Only inspected, never written: the check refuses before anything is opened.
    with pytest.raises(OutputError, match='character device'):
        check_output_file('/dev/null')


def test_overwrite_removes_only_a_bag(tmp_path):
    precious = tmp_path / 'thesis'
    precious.mkdir()
    (precious / 'chapter1.tex').write_text('years of work')
    (precious / 'metadata.yaml').write_text('not really a bag')
    r = wbv('simulate', 'rig', '--out', str(precious), '--duration', '2', '--overwrite')
    one_line_exit_2(r, 'not a bag', 'chapter1.tex')
    assert (precious / 'chapter1.tex').read_text() == 'years of work'

    bag = tmp_path / 'bag'
    assert wbv('simulate', 'rig', '--out', str(bag), '--duration', '2').returncode == 0
    r = wbv('simulate', 'rig', '--out', str(bag), '--duration', '3', '--overwrite')
    assert r.returncode == 0, r.stderr
    assert (bag / 'metadata.yaml').is_file()


@pytest.mark.parametrize('args, word', [
    (('--duration', 'inf'), '--duration'), (('--duration', '1e12'), '--duration'),
    (('--duration', '2', '--start', 'nan'), '--start')])
def test_simulate_refuses_unbounded_times(tmp_path, args, word):
    one_line_exit_2(wbv('simulate', 'rig', '--out', str(tmp_path / 'b'), *args, timeout=30),
                    word)
    assert not (tmp_path / 'b').exists()
