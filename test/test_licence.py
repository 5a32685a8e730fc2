# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""The licence: LICENSE is the Apache-2.0 text package.xml names; vendored files keep theirs."""

from __future__ import annotations

import hashlib
from pathlib import Path
import re

REPO = Path(__file__).resolve().parents[1]
# SHA-256 of https://www.apache.org/licenses/LICENSE-2.0.txt (also Debian's
# /usr/share/common-licenses/Apache-2.0).
APACHE_2_SHA256 = 'cfc7749b96f63bd31c3c42b5c471bf756814053e847c10f3eb003417bc523d30'
VENDORED = ('*.js', '*.css', '*.mjs', '*.woff', '*.woff2')


def test_license_is_the_full_apache_2_text_that_package_xml_and_setup_name() -> None:
    text = (REPO / 'LICENSE').read_bytes()
    assert hashlib.sha256(text).hexdigest() == APACHE_2_SHA256
    assert '<license>Apache-2.0</license>' in (REPO / 'package.xml').read_text()
    assert "license='Apache-2.0'" in (REPO / 'setup.py').read_text()
    readme = (REPO / 'README.md').read_text()
    assert re.search(r'## Licence\n\nwbv_ros is licensed under the Apache License', readme)
    assert 'third-party' in readme.lower() or 'Third-party' in readme


def test_every_vendored_file_has_its_licence_beside_it() -> None:
    for pattern in VENDORED:
        for path in (REPO / 'wbv_ros').rglob(pattern):
            if 'SPDX-License-Identifier: Apache-2.0' in path.read_bytes()[:400].decode(
                    'utf-8', 'replace'):
                continue  # our own file, under the package's licence
            near = [p for p in path.parent.iterdir()
                    if re.match(r'(LICEN[CS]E|COPYING|NOTICE)', p.name, re.I)
                    or re.search(r'licen[cs]e', p.name, re.I)]
            assert near, f'{path.relative_to(REPO)}: vendored without a licence file beside it'
