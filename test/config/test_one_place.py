"""One place for each default and each rule (issue 22): the rolling-radius default and the
front-axle lead rule are written once; the layers below config (the model, the signal
decoders) that cannot import it carry the same number, checked here, and the docs that show
the number are tied to it."""
import dataclasses
import inspect
import re
from pathlib import Path

import numpy as np
import pytest

from tire_traction.config.node import DEFAULT_ROLLING_RADIUS_M, NODE_PARAMETERS

REPO = Path(__file__).resolve().parents[2]
PKG = REPO / 'tire_traction'


def test_rolling_radius_default_is_half_table_1s_outer_diameter():
    """0.79 m = 1.58 m / 2 (table 1), the node's default of rolling_radius_m."""
    assert DEFAULT_ROLLING_RADIUS_M == 1.58 / 2 == 0.79
    assert NODE_PARAMETERS['rolling_radius_m'].default == DEFAULT_ROLLING_RADIUS_M


def test_lower_layers_take_the_rolling_radius_from_their_caller():
    """model.vehicle.Axle and signals.WheelGroups may not import config (layering), so they
    have no default of their own: every caller passes the radius (config's, or the node's
    parameter), and the segmenter's default is the config constant."""
    from tire_traction.analysis.segmentation import SegmentationConfig
    from tire_traction.model.vehicle import Axle
    from tire_traction.signals.decode import WheelGroups
    axle = {f.name: f.default for f in dataclasses.fields(Axle)}
    assert axle['rolling_radius'] is dataclasses.MISSING
    assert inspect.signature(WheelGroups).parameters['rolling_radius'].default is \
        inspect.Parameter.empty
    assert SegmentationConfig().rolling_radius_m == DEFAULT_ROLLING_RADIUS_M


def test_no_other_literal_rolling_radius_in_the_code():
    """The number itself appears only where it is defined (config/node.py)."""
    allowed = {'config/node.py'}
    found = []
    for p in sorted(PKG.rglob('*.py')):
        rel = p.relative_to(PKG).as_posix()
        for i, line in enumerate(p.read_text().splitlines(), 1):
            if re.search(r'(?<![\d.])0\.79(?!\d)', line) and rel not in allowed:
                found.append(f'{rel}:{i}: {line.strip()}')
    assert not found, found
    bench = (REPO / 'bench' / 'run_bench.py').read_text()
    assert not re.search(r'(?<![\d.])0\.79(?!\d)', bench)


def test_docs_that_show_the_rolling_radius_default_show_the_spec_default():
    """docs/replay.md's --rolling-radius default and docs/json.md's example options carry
    the number; they must be the default (a changed default fails here)."""
    want = f'{DEFAULT_ROLLING_RADIUS_M:g}'
    replay = (REPO / 'docs' / 'replay.md').read_text()
    got = re.findall(r'--rolling-radius`? \(?([\d.]+)', replay)
    assert got and set(got) == {want}, got
    js = (REPO / 'docs' / 'json.md').read_text()
    got = re.findall(r'"rolling_radius_m": ([\d.]+)', js)
    assert got and set(got) == {want}, got


def test_front_slip_from_lead_by_hand():
    """1 - s_f = (1 - s_r)/(1 + lead): docs/tractor.md's MFWD rows (rear 0.12, lead 0.03 ->
    front 0.14563; rear 0.20, lead 0.05 -> 0.23810), lead 0: the same slip; arrays too."""
    from tire_traction.model.vehicle import front_slip_from_lead
    assert front_slip_from_lead(0.12, 0.03) == pytest.approx(1 - 0.88 / 1.03, abs=1e-15)
    assert round(front_slip_from_lead(0.12, 0.03), 5) == 0.14563
    assert round(front_slip_from_lead(0.20, 0.05), 5) == 0.23810
    assert front_slip_from_lead(0.08, 0.0) == pytest.approx(0.08, abs=1e-15)
    got = front_slip_from_lead(np.array([0.0, 0.1, 0.5]), 0.02)
    assert np.allclose(got, [1 - 1 / 1.02, 1 - 0.9 / 1.02, 1 - 0.5 / 1.02], rtol=0, atol=1e-15)


def test_the_lead_rule_is_written_once():
    """The model, the estimator core (its tractor mode) and the synthetic MFWD runs call
    front_slip_from_lead; none writes the formula itself."""
    formula = re.compile(r'1(\.0)? - \(1(\.0)? - \w+\) / ')
    for rel in ('model/vehicle.py', 'estimator/tractor.py', 'synth/mfwd.py'):
        text = (PKG / rel).read_text()
        code = [ln for ln in text.splitlines() if formula.search(ln)
                and not ln.strip().startswith(('#', '``', '"', "'"))]
        if rel == 'model/vehicle.py':       # the definition itself
            assert len(code) == 1 and 'return' in code[0], code
        else:
            assert not code, (rel, code)
            assert 'front_slip_from_lead(' in text, rel


def test_settings_defaults_are_the_specs():
    """The SI settings objects' own defaults are the parameter specs' (IdentifySettings and
    AdviceSettings and the core's CoreSettings take them from the specs; this keeps it so):
    a default changed in one place only fails here."""
    from tire_traction.config import AdviceSettings, IdentifySettings, identify_settings
    from tire_traction.estimator.core import CoreSettings
    assert identify_settings({}) == (IdentifySettings(), AdviceSettings())
    assert CoreSettings() == CoreSettings.from_params({})
    assert IdentifySettings().min_slip_step == 0.02 and AdviceSettings().period_s == 1.0
