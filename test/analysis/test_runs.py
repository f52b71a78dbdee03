"""analysis.runs: topic resolution, joint selection (one, several, every joint within 1 %),
what a read found (RunInfo)."""
import pytest

from tire_traction import bagio
from tire_traction.analysis.runs import RunInfo, RunTopics, read_run, resolve_topic

from helpers.bags import JS, simple_streams, write_bag


def test_resolve_topic_and_run_topics():
    assert resolve_topic('wheel_speed') == '/wheel_speed'
    assert resolve_topic('wheel_speed', 'tractor') == '/tractor/wheel_speed'
    assert resolve_topic('wheel_speed', '/tractor/') == '/tractor/wheel_speed'
    assert resolve_topic('/abs/topic', 'tractor') == '/abs/topic'
    t = RunTopics.make('wheel_speed', '/radar', 'drawbar_force', joints=' a, b ,',
                       namespace='ns')
    assert t == RunTopics('/ns/wheel_speed', '/radar', '/ns/drawbar_force', ('a', 'b'))
    assert RunTopics.make(joints=['x']).joints == ('x',) and RunTopics.make().joints == ()
    assert RunTopics() == RunTopics.make()


def _two_joints(tmp_path, name, other_factor):
    # other_joint at other_factor * 2.5 rad/s with effort 0; rear_left 2.5 rad/s, 400 N m
    return write_bag(tmp_path / name, simple_streams(effort=400.0), extra_joint=True,
                     joint='rear_left', other_velocity=other_factor)


def test_every_joint_when_they_agree_within_one_percent(tmp_path):
    p = _two_joints(tmp_path, 'b', 1.004)              # 0.4 % apart: one driven axle
    run = read_run(p, progress=False)
    mean = (2.5 * 1.004 + 2.5) / 2
    assert run['wheel'][1].tolist() == pytest.approx([mean] * 50, rel=1e-12)
    # torque: the input power sum T_i omega_i over the mean speed
    assert run['torque'][1].tolist() == pytest.approx([400.0 * 2.5 / mean] * 50, rel=1e-12)
    info = run['info']
    assert isinstance(info, RunInfo) and not info.skipped and not info.warnings
    assert info.wheel_type == JS and info.messages_read == 125 and not info.truncated
    assert set(info.as_dict()) == {'path', 'storage', 'messages_read', 'truncated', 'topics',
                                   'wheel_type', 'ground_type'}


def test_selected_joints_are_averaged_whatever_their_speeds(tmp_path):
    p = _two_joints(tmp_path, 'b', 0.0)
    run = read_run(p, RunTopics.make(joints='other_joint,rear_left'), progress=False)
    assert run['wheel'][1].tolist() == [1.25] * 50
    assert run['torque'][1].tolist() == [400.0 * 2.5 / 1.25] * 50
    run = read_run(p, RunTopics.make(joints='rear_left'), progress=False)
    assert run['wheel'][1].tolist() == [2.5] * 50 and run['torque'][1].tolist() == [400.0] * 50


def test_joints_that_disagree_are_skipped_with_the_reason(tmp_path):
    p = _two_joints(tmp_path, 'b', 1.02)               # 2 % apart, no joint selected
    with pytest.raises(bagio.EmptyBag) as ei:
        read_run(p, progress=False)
    e = str(ei.value)
    assert 'topic /wheel_speed' in e and '50 skipped' in e and 'differ by more than 1%' in e
    assert 'other_joint' in e and 'rear_left' in e and '--joint' in e
    assert ei.value.warnings and all('/wheel_speed' in w for w in ei.value.warnings)


# ----------------------------------------------------------------------------- issue 12
# causes kept on the way to an error (item 5): bags by independent writers (helpers.variants)
from tire_traction.analysis.runs import stream_run  # noqa: E402
from tire_traction.errors import SegmentationError  # noqa: E402

from helpers import variants as V  # noqa: E402


def _late_force_bag(tmp_path):
    """The short run with the force topic logged 15 s after its stamps, split in two files
    without metadata.yaml: every force sample is beyond the 10 s reorder horizon."""
    return V.split(2, metadata=False)(V.logged_late(V.bundled_run(60.0)), tmp_path / 'late')


def test_segmentation_error_carries_the_runs_and_the_segmenters_warnings(tmp_path):
    seg, info = stream_run(_late_force_bag(tmp_path), progress=False)
    assert any('metadata.yaml missing' in w for w in info.warnings)
    with pytest.raises(SegmentationError) as ei:
        seg.finish()
    e = ei.value
    assert 'no pass found' in str(e)            # all but the last 5 s of force dropped late
    assert any('metadata.yaml missing' in w for w in e.warnings)
    assert any(w.startswith('force: ') and 'reorder horizon' in w for w in e.warnings)


def test_the_commands_print_the_causes_before_the_error(tmp_path, capsys):
    from tire_traction.cli import calibrate, estimate, replay
    late = _late_force_bag(tmp_path)
    for main in (replay.main, calibrate.main):
        assert main([str(late)]) == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert 'error: ' in lines[-1] and 'no pass found' in lines[-1]
        warned = ' '.join(lines[:-1])
        assert 'metadata.yaml missing' in warned and 'force: ' in warned, lines
    # estimate: a missing topic, explained by the reader's warning
    run = V.bundled_run(5.0)
    bag = V.split(2, metadata=False)(run.replace(m for m in run.messages
                                                 if m.topic != '/ground_speed'),
                                     tmp_path / 'nog')
    assert estimate.main([str(bag), '--out', str(tmp_path / 'est'), '--quiet']) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert 'topic /ground_speed not found' in lines[-1]
    assert any('warning' in x and 'metadata.yaml missing' in x for x in lines[:-1])


def test_run_info_says_how_the_bag_was_compressed(tmp_path):
    run = V.bundled_run(30.0)
    for build, want in ((V.file_compressed('sqlite3'), 'zstd file'),
                        (V.message_compressed('mcap'), 'zstd message'),
                        (V.mcap_dir(), '')):
        info = read_run(build(run, tmp_path / (want.replace(' ', '_') or 'none')),
                        progress=False)['info']
        assert info.compression == want
        assert not info.warnings


def test_a_signal_dropped_entirely_as_late_says_so_in_the_error():
    from tire_traction.analysis.segmentation import (FORCE, GROUND, WHEEL,
                                                     StreamingSegmenter)
    seg = StreamingSegmenter()
    seg.input_warnings = ['from the reader']
    S = 1_000_000_000
    for k in range(3000):                       # 60 s at 50 Hz; force stamped 15 s back
        t = k * S // 50 + 15 * S
        seg.add(WHEEL, t, 2.0)
        seg.add(GROUND, t, 1.4)
        if k >= 1000:
            seg.add(FORCE, t - 15 * S - 20 * S, 3000.0)
    with pytest.raises(SegmentationError) as ei:
        seg.finish()
    assert ('no finite drawbar force samples (2000 of 2000 received were stamped more than '
            '10 s before the newest stamp read') in str(ei.value)
    assert ei.value.warnings[0] == 'from the reader'
    assert any('reorder horizon' in w for w in ei.value.warnings[1:])
