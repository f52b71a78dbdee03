"""Issue 21, play's numeric options: every value outside its range is one line on stderr
naming the option, the value and the range, exit 2, before anything is read or published
(``--max-msgs-per-s 0`` was a ZeroDivisionError, ``--wait-timeout -1`` was accepted)."""
from pathlib import Path

import pytest

from tire_traction.cli import play

BAG = str(Path(__file__).resolve().parents[2] / 'bags' / 'plowing_u650')

REFUSED = [
    (['--max-msgs-per-s', '0'], "'0' is not a finite number > 0 msg/s"),
    (['--max-msgs-per-s', '-5'], "'-5' is not a finite number > 0 msg/s"),
    (['--max-msgs-per-s', 'inf'], "'inf' is not a finite number > 0 msg/s"),
    (['--wait-timeout', '-1'], "'-1' is not a finite number >= 0 s"),
    (['--wait-timeout', 'nan'], "'nan' is not a finite number >= 0 s"),
    (['--rate', '-1'], "'-1' is not a finite number >= 0 or 'max'"),
    (['--rate', 'nan'], "'nan' is not a finite number >= 0 or 'max'"),
    (['--rate', 'inf'], "'inf' is not a finite number >= 0 or 'max'"),
    (['--rate', 'fast'], "'fast' is not a finite number >= 0 or 'max'"),
    (['--qos-depth', '0'], "'0' is not an integer in [1, 5000]"),
    (['--qos-depth', '5001'], "'5001' is not an integer in [1, 5000]"),
    (['--qos-depth', 'many'], "'many' is not an integer in [1, 5000]"),
    (['--wait-subscribers', '-1'], "'-1' is not an integer >= 0"),
]


@pytest.mark.parametrize('args, message', REFUSED, ids=[' '.join(a) for a, _ in REFUSED])
def test_out_of_range_option_is_one_line_exit_2(args, message, capsys):
    with pytest.raises(SystemExit) as e:
        play.main([BAG, *args])
    assert e.value.code == 2
    out, err = capsys.readouterr()
    assert err.splitlines() == [f'play: error: argument {args[0]}: {message} (see --help)']
    assert not out


def test_a_missing_value_or_bag_is_one_line_exit_2(capsys):
    for argv, message in (([BAG, '--wait-timeout'], 'argument --wait-timeout: expected one '
                                                    'argument'),
                          ([], 'the following arguments are required: bag')):
        with pytest.raises(SystemExit) as e:
            play.main(argv)
        assert e.value.code == 2
        assert capsys.readouterr().err.splitlines() == [f'play: error: {message} (see --help)']


@pytest.mark.parametrize('args', [['--rate', '0'], ['--rate', 'MAX'], ['--rate', '1e-9'],
                                  ['--qos-depth', '1'], ['--qos-depth', '5000'],
                                  ['--wait-timeout', '0'], ['--wait-subscribers', '0'],
                                  ['--max-msgs-per-s', '1e-3']])
def test_the_edges_of_the_ranges_are_accepted(args):
    a = play.parse([BAG, *args])
    assert a.rate >= 0.0 and 1 <= a.qos_depth <= 5000 and a.max_msgs_per_s > 0
