"""The sensor-faults chapter's plan and verdicts (mpdlib.studies.sensorfaults, mpdlib.report.faultspage)."""

import pytest

from mpdlib.studies import sensorfaults as sf


def _entry(**kw):
    e = {"run_completed": True, "max_bhp_err_bar": 0.2, "flagged": True, "flag_delay_s": 0.0}
    return {**e, **kw}


@pytest.mark.parametrize("name, kw, ok", [
    ("spike", {}, True), ("spike", {"max_bhp_err_bar": 0.6}, False), ("nan", {"flagged": False}, True),
    ("stuck", {"flag_delay_s": 59.0}, True), ("stuck", {"flag_delay_s": 61.0}, False),
    ("stuck", {"flagged": False, "flag_delay_s": None}, False),
    ("negative_flow", {"max_bhp_err_bar": 1.9}, True), ("negative_flow", {"max_bhp_err_bar": 2.1}, False),
    ("negative_flow", {"flag_delay_s": 5.0}, False), ("bad_stamp", {"flagged": False}, False),
    ("inf", {"run_completed": False}, False), ("stuck", {"outside_2sigma_after_flag_s": 61.0}, False),
    ("stuck", {"outside_2sigma_after_flag_s": 60.0, "flag_delay_s": 17.0}, True)])
def test_the_targets_of_the_issue(name, kw, ok):
    assert sf.targets_met(_entry(**kw), name) is ok


def test_every_fault_lies_inside_the_shortest_run():
    cfg = sf.SensorFaultsChapter()
    lo = 2600.0                                      # the shortest run the schema allows
    with pytest.raises(ValueError, match="t_end_s"):
        sf.SensorFaultsChapter(t_end_s=lo - 1)
    assert set(sf.FAULTS) == {"nan", "inf", "spike", "stuck", "negative_flow", "bad_stamp"}
    assert all(f[2] < lo for f in sf.FAULTS.values())
    assert cfg.params("ors", sf.FAULTS["stuck"])["faults"] == [["stuck", 1900.0, 2500.0, "pout"]]
    with pytest.raises(ValueError, match="systems"):
        sf.SensorFaultsChapter(systems=[])
    with pytest.raises(ValueError):
        sf.SensorFaultsChapter(systems=["riserless"])


def test_a_run_that_raises_is_a_result_not_the_chapters_end():
    cfg = sf.SensorFaultsChapter(t_end_s=2600.0, wellsim_cells=20)
    res, err = sf.run_one(cfg, "agr", "bad_stamp", "off", {})     # unguarded: the mis-stamped packet raises
    assert res is None and "stamp" in err
    entry = sf.fault_entry(res, err, "bad_stamp")
    assert entry["run_completed"] is False and entry["error"] == err and not sf.targets_met(entry, "bad_stamp")


def test_a_guarded_spike_adds_little_and_is_flagged():
    cfg = sf.SensorFaultsChapter(t_end_s=2600.0, wellsim_cells=20)
    cache = {}
    clean, _ = sf.run_one(cfg, "agr", None, "on", cache)
    res, err = sf.run_one(cfg, "agr", "spike", "on", cache)
    assert err is None
    e = sf.fault_entry(res, None, "spike", clean)
    assert e["flagged"] and e["added_bhp_err_bar"] < 0.1 and sf.targets_met(e, "spike")
