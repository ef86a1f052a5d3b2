"""Ctrl-C during a run on a LocalCluster: one line, exit 130, nothing written, no worker left.

A terminal's Ctrl-C signals the whole foreground process group, workers included; before the
workers were spawned with SIGINT ignored, each printed a KeyboardInterrupt traceback.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX process groups")
def test_ctrl_c_on_the_process_group_stops_the_tuner_cleanly(tmp_path):
    out = tmp_path / "t.json"
    proc = subprocess.Popen(
        [sys.executable, "-m", "fodesign.cli", "tune", "repaired", "--controller", "pid",
         "--budget", "400", "--workers", "2", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        # a terminal's shell starts fodesign with SIGINT at its default; a test process may
        # not (an ignored signal is inherited), and then Ctrl-C could never reach the tuner
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        seen = ""
        while "simulations" not in seen and time.monotonic() < deadline:  # cluster is up
            seen += proc.stderr.readline()
        assert "simulations" in seen, seen
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "fodesign: interrupted"
    assert not out.exists()
