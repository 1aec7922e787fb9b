"""User errors: one line, and they cross process boundaries intact."""

import pickle

from offboard_fxt.errors import ConfigError, FlightError, Location, UserError


def test_config_error_names_file_where_and_message_in_one_line():
    e = ConfigError("m.yaml", "line 3: segments[0].speed_m_s", "expected > 0, found -1")
    assert str(e) == "m.yaml: line 3: segments[0].speed_m_s: expected > 0, found -1"
    assert "\n" not in str(e) and isinstance(e, UserError) and e.exit_code == 2
    # AND the location is structured: file, line and field path
    assert e.where == Location("m.yaml", 3, "segments[0].speed_m_s")
    assert ConfigError("p.plan", "mission.items[2]", "bad").where == Location("p.plan", None, "mission.items[2]")


def test_errors_survive_pickling_as_a_worker_process_sends_them():
    # GIVEN errors raised in a process-pool or Dask worker WHEN pickled back THEN they are equal
    for e in (ConfigError("m.yaml", "line 3", "bad"), FlightError("offboard refused")):
        back = pickle.loads(pickle.dumps(e))
        assert type(back) is type(e) and str(back) == str(e)
