"""A bag recorded by the estimator node scores the same as the bag it was fed.

The short run (test/helpers/variants.py: the bundled plowing run's first three passes, 212 s,
25 441 messages, rewritten by the rosbags Writer; its points are the whole run's first three,
test_variants.py) is published message by message, as recorded (the raw CDR bytes), into a
live in-process estimator; the node's own MCAP log is then scored by the replay tool and
must give the same points and metrics as the bag it was fed.  (The whole run, 81 494
messages, took ~5 s of CPU for the same property; `make run` does the same across processes,
through the player and DDS discovery, at 10x real time.)
"""
import json

import pytest
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from tire_traction.cli import replay
from tire_traction.bagio import open_bag
from tire_traction.estimator.node import TractionEstimator

from helpers import variants as V

INPUTS = {"/wheel_speed": "wheel_speed", "/ground_speed": "ground_speed",
          "/drawbar_force": "drawbar_force"}
BATCH = 400     # published before waiting for the node to catch up (QoS depth 5000)


def _scores(path, out):
    assert replay.main([str(path), "--json", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    return doc["points"], doc["metrics"]


def test_node_log_scores_the_same_as_the_bag(ros, tmp_path):
    short = V.short_run()
    bag_dir = V.rosbags_dir()(short, tmp_path / "short")
    est = ros.add(TractionEstimator(context=ros.context, parameter_overrides=[
        Parameter("log_dir", value=str(tmp_path / "logs")),
        Parameter("qos_reliability", value="reliable"),
        Parameter("qos_depth", value=5000)]))
    node = ros.node("bag_source")
    pubs, sent = {}, {t: 0 for t in INPUTS}
    with open_bag(bag_dir) as bag:
        for topic in INPUTS:
            msgtype = bag.topics[topic].msgtype
            mod, _, name = msgtype.split("/")
            cls = getattr(__import__(f"{mod}.msg", fromlist=[name]), name)
            pubs[topic] = node.create_publisher(cls, topic, QoSProfile(depth=5000))
        assert ros.spin_until(lambda: all(p.get_subscription_count() >= 1
                                          for p in pubs.values()), 10.0)

        def caught_up():
            return all(est.core.input_stats(name).count >= sent[t] for t, name in INPUTS.items())

        for i, m in enumerate(bag.messages(list(INPUTS))):
            pubs[m.topic].publish(bytes(m.data))
            sent[m.topic] += 1
            if i % BATCH == BATCH - 1:
                assert ros.spin_until(caught_up, 10.0), (sent, {t: est.core.input_stats(n).count
                                                                for t, n in INPUTS.items()})
        assert ros.spin_until(caught_up, 10.0)
    assert sum(sent.values()) == len(short.messages) == 25441
    ros.nodes.remove(est)
    est.destroy_node()                       # closes the MCAP log
    logs = list((tmp_path / "logs").iterdir())
    assert len(logs) == 1
    with open_bag(logs[0]) as log:
        assert {t: log.topics[t].count for t in INPUTS} == sent
    bag_points, bag_metrics = _scores(bag_dir, tmp_path / "bag.json")
    log_points, log_metrics = _scores(logs[0], tmp_path / "log.json")
    assert log_points == bag_points
    assert log_metrics == bag_metrics
    assert len(bag_points) == 3
    assert bag_metrics["elliptic"]["mad_n"] == pytest.approx(277.4, abs=0.1)
