"""MCAP logs written by quad-sim, read with the official ``mcap`` Python
reader (JSON decoding)."""

import json

import numpy as np
import pytest
from mcap.decoder import DecoderFactory
from mcap.reader import make_reader

import quadctl

PER_SAMPLE = {
    "/state": "quad.State",
    "/measured": "quad.MeasuredState",
    "/reference": "quad.Reference",
    "/tracking_error": "quad.TrackingError",
    "/command": "quad.Command",
    "/rotors": "quad.RotorSpeeds",
    "/disturbance": "quad.Disturbance",
    "/diagnostics": "quad.Diagnostics",
    "/pose": "foxglove.PoseInFrame",
    "/reference_pose": "foxglove.PoseInFrame",
    "/tf": "foxglove.FrameTransform",
}
ONCE = {"/run_info": "quad.RunInfo", "/metrics": "quad.RunMetrics"}


class JsonDecoder(DecoderFactory):
    def decoder_for(self, message_encoding, schema):
        if message_encoding == "json":
            return lambda data: json.loads(data)
        return None


def read(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[JsonDecoder()], validate_crcs=True)
        summary = reader.get_summary()
        messages = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            messages.setdefault(channel.topic, []).append((schema, channel, message, decoded))
    return summary, messages


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    path = tmp_path_factory.mktemp("mcap") / "step.mcap"
    s = quadctl.Scenario.builtin("step-1m")
    s.duration = 2.0
    s.noise = "typical"
    result = quadctl.simulate(s, "lqr", mcap=str(path))
    assert result.completed and result.mcap == str(path)
    return result, read(path)


def test_channels_and_schemas(logged):
    _, (summary, messages) = logged
    topics = {c.topic: c for c in summary.channels.values()}
    assert set(topics) == set(PER_SAMPLE) | set(ONCE)
    for topic, name in {**PER_SAMPLE, **ONCE}.items():
        ch = topics[topic]
        assert ch.message_encoding == "json"
        schema = summary.schemas[ch.schema_id]
        assert schema.name == name and schema.encoding == "jsonschema"
        js = json.loads(schema.data)
        assert js["type"] == "object"
        # Every message is described by its schema: required fields present,
        # no field the schema does not know.
        for _, _, _, msg in messages[topic][:5]:
            assert set(js.get("required", [])) <= set(msg), topic
            assert set(msg) <= set(js["properties"]), (topic, set(msg) - set(js["properties"]))
    assert summary.chunk_indexes and all(c.compression == "zstd" for c in summary.chunk_indexes)


def test_message_counts(logged):
    result, (summary, messages) = logged
    n = len(result)
    assert n == 201
    counts = {summary.channels[c].topic: k for c, k in summary.statistics.channel_message_counts.items()}
    for topic in PER_SAMPLE:
        assert len(messages[topic]) == counts[topic] == n, topic
    for topic in ONCE:
        assert len(messages[topic]) == counts[topic] == 1, topic
    assert summary.statistics.message_count == 11 * n + 2


def test_values_match_the_run(logged):
    result, (_, messages) = logged
    t = result.t
    logt = np.array([m.log_time for _, _, m, _ in messages["/state"]])
    np.testing.assert_array_equal(logt, np.round(t * 1e9).astype(np.int64))
    st = np.array(
        [
            [d["position"]["x"], d["position"]["y"], d["position"]["z"], d["velocity"]["x"], d["velocity"]["y"], d["velocity"]["z"],
             d["euler"]["roll"], d["euler"]["pitch"], d["euler"]["yaw"], d["rates"]["p"], d["rates"]["q"], d["rates"]["r"]]
            for *_, d in messages["/state"]
        ]
    )
    # JSON carries the shortest round-trip decimal: values are bit-exact.
    np.testing.assert_array_equal(st, result.state)
    meas = np.array([[d["position"]["x"], d["euler"]["roll"]] for *_, d in messages["/measured"]])
    np.testing.assert_array_equal(meas, result.measured[:, [0, 6]])
    assert np.abs(result.measured - result.state).max() > 0  # noise was on
    dem = np.array([[d["demanded"][k] for k in ("thrust", "tau_x", "tau_y", "tau_z")] for *_, d in messages["/command"]])
    np.testing.assert_array_equal(dem, result.demanded)
    rot = np.array([[d["speed"][k] for k in ("w1", "w2", "w3", "w4")] for *_, d in messages["/rotors"]])
    np.testing.assert_array_equal(rot, result.rotor_speeds)
    ref = np.array([[d["position"]["x"], d["position"]["z"]] for *_, d in messages["/reference"]])
    np.testing.assert_array_equal(ref, result.reference_position[:, [0, 2]])
    # Poses: the quaternion of the Z-Y-X Euler angles, unit length.
    q = np.array([[d["pose"]["orientation"][k] for k in "xyzw"] for *_, d in messages["/pose"]])
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=1e-12)
    tf = messages["/tf"][-1][3]
    assert tf["parent_frame_id"] == "world" and tf["child_frame_id"] == "base_link"
    assert tf["translation"]["x"] == result.state[-1, 0]
    info = messages["/run_info"][0][3]
    assert info["scenario"] == "step-1m" and info["controller"] == "lqr"
    assert info["plant_rate"] == 1000.0 and info["record_rate"] == 100.0
    met = messages["/metrics"][0][3]
    assert met["end"] == "completed" and met["error"] is None
    assert met["metrics"]["distance_rms"] == pytest.approx(result.metrics["distance_rms"], rel=1e-15)
    assert met["steps"] == result.steps == 2000


def test_a_stopped_run_still_writes_a_complete_log(tmp_path):
    class Off:
        """Motors off: the vehicle drops from 1 m and crashes at the floor."""

        def update(self, t, state, reference):
            return np.zeros(4)

    s = quadctl.Scenario.builtin("step-1m")
    path = tmp_path / "crash.mcap"
    result = quadctl.simulate(s, Off(), mcap=str(path))
    assert not result.completed and result.end == "crashed"
    assert "floor" in result.error or "below" in result.error
    assert result.stop_time == pytest.approx(np.sqrt(2 / 9.81), abs=2e-3)
    summary, messages = read(path)
    met = messages["/metrics"][0][3]
    assert met["end"] == "crashed" and met["error"] == result.error
    assert len(messages["/state"]) == len(result)
    assert messages["/state"][-1][3]["position"]["z"] < 0.0


def test_unwritable_path_is_an_os_error():
    with pytest.raises(OSError):
        quadctl.simulate(quadctl.Scenario.builtin("step-1m"), "lqr", mcap="/nonexistent-dir/x.mcap")
