"""Every command that reads ``--params`` accepts and refuses the params files the node
accepts and refuses (issue 21: one-line errors, exit 2, the parameter, file and line; issue
22: one check for all).  The files and the node's verdicts are those of
test/estimator/test_params_agree.py (helpers/params_cases.py), where the node itself is run on
each; here ``model``, ``replay`` and ``calibrate`` get the same files.

Before the one check, ``replay --params F`` with ``wheel_joint: 7`` ended in a TypeError
traceback (exit 1), and with ``ground_speed_topic: 5``, ``smoothing_window: 0`` or
``sync_tolerance_s: -1`` it ran, looking for a topic ``/5`` or ignoring the value."""
import pytest

from helpers.bags import run_bag
from helpers.params_cases import CASES
from tire_traction.cli import calibrate, model, replay


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    d = tmp_path_factory.mktemp('bag')
    run_bag(d, name='small', passes=[(12, 2500, 0.1, 1.8), (12, 4000, 0.2, 1.5)])
    return d / 'small'


def _write(tmp_path, lines):
    f = tmp_path / 'params.yaml'
    f.write_text('/**:\n  ros__parameters:\n' + ''.join(f'    {ln}\n' for ln in lines))
    return f


#: refused by the node's tractor mode when it starts (it must know the rear wheels' joints),
#: not by the file check: replay and calibrate take the rear joints from ``--joint`` too and
#: without either use every joint of the JointState ("joints all" in the report's first
#: line, docs/tractor.md); model has no joints
NODE_START_RULES = {'tractor without rear joints'}

COMMANDS = {
    'model': lambda bag, f: model.main(['--params', str(f), '--quiet']),
    'replay': lambda bag, f: replay.main([str(bag), '--params', str(f), '--quiet']),
    'calibrate': lambda bag, f: calibrate.main([str(bag), '--params', str(f)]),
}


@pytest.mark.parametrize('case, lines, refused', CASES, ids=[c[0] for c in CASES])
def test_model_replay_and_calibrate_agree_with_the_node(tmp_path, capfd, bag, case, lines,
                                                        refused):
    f = _write(tmp_path, lines)
    if case in NODE_START_RULES:
        refused = None
    for name, run in COMMANDS.items():
        rc = run(bag, f)
        err = capfd.readouterr().err.strip().splitlines()
        refusals = [e for e in err if e.startswith(f'tire-traction {name}: error:')
                    and 'parameter' in e]
        if refused is None:
            assert not refusals, (name, case, err)
            # a file the node takes is scored (calibrate: 2 passes are too few to fit
            # every parameter it may refuse the run, never the file)
            assert rc == 0 or (name == 'calibrate' and rc == 2), (name, case, err)
            continue
        assert rc == 2 and len(err) == 1 and refusals, (name, case, err)
        assert refused in refusals[0], (name, case, refusals[0])
        assert f'params file {f} line ' in refusals[0] or 'tractor' in refusals[0] or \
            refused.startswith('axle.'), (name, case, refusals[0])
