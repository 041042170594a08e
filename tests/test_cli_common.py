"""Tests for coilpath.cli.common: the progress display starts no thread (the figures stage forks only without one)."""

import threading

from coilpath.cli.common import Stages


def test_the_stage_bar_runs_no_refresh_thread(capsys):
    before = threading.active_count()
    with Stages(("trajectory", "figures"), enabled=True) as bar:
        bar.step("trajectory")
        bar.step("figures")
        assert threading.active_count() == before  # redrawn at each stage instead
    assert "done" in capsys.readouterr().err  # the last state is drawn
