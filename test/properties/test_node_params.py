"""The parameters this change added, at the boundary: a bad value or an unknown key stops start-up with a message
naming it (from_dict raises ConfigError; the nodes turn that into exit code 2, test_bridge_dds)."""
from __future__ import annotations

import pytest

from merge_recorder.recorder_node import RecorderParams
from merge_world.config import ConfigError, from_dict
from sumo_bridge.fault_relay import RelayParams


@pytest.mark.parametrize("key,value", [("drain_quiet", 0.0), ("drain_timeout", -1.0), ("depth", 0), ("take_period", 0.0)])
def test_recorder_names_a_non_positive_value(key, value):
    with pytest.raises(ConfigError, match=rf"must be > 0: {key} = {value!r}$"):
        from_dict(RecorderParams, {key: value}, "recorder")


def test_recorder_names_an_unknown_key():
    with pytest.raises(ConfigError, match="unknown key.*drain_quite"):
        from_dict(RecorderParams, {"drain_quite": 0.3}, "recorder")


@pytest.mark.parametrize("key,value,message", [("zstd_level", 0, "zstd_level must be 1..22"),
                                               ("zstd_level", 23, "zstd_level must be 1..22"),
                                               ("reliability", "reliable", "reliability must be match or best_effort")])
def test_recorder_names_a_bad_compression_level_or_reliability(key, value, message):
    with pytest.raises(ConfigError, match=message):
        from_dict(RecorderParams, {key: value}, "recorder")


def test_relay_names_a_negative_reader_count_and_an_unknown_key():
    with pytest.raises(ConfigError, match="min_output_readers must be >= 0"):
        from_dict(RelayParams, {"min_output_readers": -1}, "fault_relay")
    with pytest.raises(ConfigError, match="unknown key.*min_readers"):
        from_dict(RelayParams, {"min_readers": 1}, "fault_relay")
    assert from_dict(RelayParams, {"min_output_readers": 0}, "fault_relay").min_output_readers == 0
