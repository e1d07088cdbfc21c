"""Without ``TELEOP_STUDY_RAY_ADDRESS`` the server never imports Ray (a large import, and
a dependency a lab without a cluster need not install)."""

from __future__ import annotations

import subprocess
import sys


def test_the_server_and_its_workers_import_no_ray():
    code = ("import sys, app.main, app.services.live, app.live.worker, app.cli.main; "
            "print(sorted(m for m in sys.modules if m == 'ray' or m.startswith('ray.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
