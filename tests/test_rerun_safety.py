"""Reruns a user can trust (tools/run_chapter.py): values checked before any kernel starts, a failed override
keeps the good page, list values pass through P, an outage outside the run is refused."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mpdlib.studies.estimation import StudyConfig

REPO = Path(__file__).resolve().parent.parent
TOOL = REPO / "tools" / "run_chapter.py"


def check(cid, params, book):
    return subprocess.run([sys.executable, str(TOOL), cid, "--check", "--params", params, "--book-dir", str(book)],
                          capture_output=True, text=True, cwd=REPO)


def test_a_bad_override_is_refused_in_one_line_and_the_page_is_kept(tmp_path):
    page = tmp_path / "nominal-agr.ipynb"
    page.write_text(json.dumps({"cells": []}))
    data = tmp_path / "nominal-agr.metrics.json"
    data.write_text("{}")
    r = check("nominal-agr", "t_end_s=-5", tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "t_end_s = -5 s is out of range; allowed range (0, 1e+06] s" in lines[0]
    assert "the previous page is kept" in lines[0]
    assert page.exists() and data.exists()


def test_list_values_pass_through_p_and_an_outage_outside_the_run_is_refused(tmp_path):
    assert check("outage-pout-ors", "t_end_s=300 pout_outages_s=[[100,150]]", tmp_path).returncode == 0
    r = check("outage-pout-ors", "t_end_s=300", tmp_path)          # the studies file's 1000-1300 s outage
    assert r.returncode == 2 and "pout_outages_s window [1000, 1300] s is out of range" in r.stderr
    with pytest.raises(ValueError, match=r"bhp_outages_s window \[2900, 3100\] s is out of range"):
        StudyConfig.from_params(t_end_s=3000.0, bhp_outages_s=[[2900.0, 3100.0]])
