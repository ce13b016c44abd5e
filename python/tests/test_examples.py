"""python/examples/figures.py runs on a fresh analysed campaign and writes both figures."""

from __future__ import annotations

import subprocess
import sys

from conftest import REPO


def test_figures_example_writes_both_pngs(tiny_campaign, tmp_path):
    script = REPO / "python" / "examples" / "figures.py"
    p = subprocess.run([sys.executable, script, tiny_campaign, tmp_path], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    for name in ("fig1_flow_curve.png", "fig2_force_distribution.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert p.stdout.count("wrote ") == 2
