"""The per-bag work of ``tire-traction replay`` and ``tire-traction calibrate``, as a library:
the tractor-level set-up of a params file, the models to score, reading and segmenting a
run, scoring it (the replay's result and its JSON document) and calibrating it.

The two commands and ``tire-traction season`` call these
functions, so a season's numbers for a bag are those of the single-bag commands by
construction.  SI units inside (N, m, slip 0-1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, List, Mapping, Optional, Sequence

import numpy as np

from ..errors import AnalysisError

__all__ = ["jsonable", "parse_models", "load_params", "segmentation_config", "run_topics",
           "node_value", "load_node_params",
           "apply_tractor", "tractor_setup", "tractor_header", "run_models", "run_topics_for",
           "ReplayRun", "replay_run", "replay_document", "calibrate_run", "calibrate_document"]


def jsonable(x):
    """NaN/inf -> None, numpy scalars -> Python, recursively."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.generic):
        return jsonable(x.item())
    return x


# ----------------------------------------------------------------------------- run options
def parse_models(text):
    """The model kinds of ``--models`` (``all``: every kind); ModelError for unknown ones."""
    from ..errors import ModelError
    from ..model import MODEL_KINDS
    kinds = list(MODEL_KINDS) if text.strip() in ('', 'all') else \
        list(dict.fromkeys(k.strip() for k in text.split(',') if k.strip()))
    bad = [k for k in kinds if k not in MODEL_KINDS]
    if bad or not kinds:
        raise ModelError(f'unknown model(s) {", ".join(bad) or "(none)"}: choose from '
                         f'{", ".join(MODEL_KINDS)} or all', '--models')
    return kinds


def load_params(path=None, overrides=None) -> dict:
    """Defaults, updated from a params file (a node params file works too) and overrides,
    validated; ParameterError (one line, file and line) otherwise."""
    from ..config import defaults, model_parameters_from_file, validate
    p = defaults()
    if path:
        p.update(model_parameters_from_file(path))
    if overrides:
        p.update(overrides)
    return validate(p)


def load_node_params(path=None, overrides=None) -> dict:
    """The node's view of a params file, as ``tire-traction estimate`` runs the core: model
    defaults and node parameter defaults, updated from the file's model, node, vehicle and
    ``identify.*`` / ``map.*`` entries, then ``overrides`` (e.g. topic flags); the model
    parameters validated.  The file's values are checked as the node checks them at start-up
    (:func:`tire_traction.config.params_file.node_parameters_from_file`), so a file the node
    refuses is refused here.  ParameterError (one line, the parameter, file and line) /
    OSError otherwise."""
    from ..config import PARAMETERS, ROS_STANDARD_PARAMETERS, defaults, node_defaults, validate
    from ..config.params_file import node_parameters_from_file
    params = {**defaults(), **node_defaults()}
    if path:
        params.update({k: v for k, v in node_parameters_from_file(path).items()
                       if k not in ROS_STANDARD_PARAMETERS})
    params.update(overrides or {})
    params.update(validate({k: v for k, v in params.items() if k in PARAMETERS}))
    return params


def node_value(opts, name: str):
    """The node parameter ``name`` as the node reads it from ``opts.params`` (a node params
    file, checked as the node checks it: ParameterError naming the parameter, file and line;
    none: the node's default)."""
    return _node_values(opts)(name)


def _node_values(opts):
    """``value(name)``: the node parameter as :func:`node_value` gives it, the params file
    read and checked once for all the names asked."""
    from ..config import NODE_PARAMETERS
    from ..config.params_file import checked_file_values
    path = getattr(opts, 'params', None)
    found = checked_file_values(path) if path else {}
    return lambda name: found[name] if name in found else NODE_PARAMETERS[name].default


def run_topics(opts):
    """The :class:`~tire_traction.analysis.runs.RunTopics` of the run options ``opts`` (an
    object with ``wheel_topic``, ``ground_speed_topic``, ``force_topic``, ``joint``,
    ``namespace`` and optionally ``params``: replay's and calibrate's argparse namespace).
    A topic or the joints that are None come from ``opts.params`` as the node reads them
    (``wheel_speed_topic``, ``ground_speed_topic``, ``drawbar_force_topic``,
    ``wheel_joint``; docs/field.md), else the node's defaults."""
    from .runs import RunTopics
    value = _node_values(opts)

    def pick(v, name):
        return v if v is not None else str(value(name))
    joint = opts.joint if opts.joint is not None else (value('wheel_joint') or None)
    return RunTopics.make(pick(opts.wheel_topic, 'wheel_speed_topic'),
                          pick(opts.ground_speed_topic, 'ground_speed_topic'),
                          pick(opts.force_topic, 'drawbar_force_topic'), joint, opts.namespace)


def segmentation_config(opts):
    """The :class:`~tire_traction.analysis.segmentation.SegmentationConfig` of the run
    options ``opts`` (``windows``, ``trim`` = (seconds, fraction), ``force_threshold`` [N],
    ``min_speed`` [m/s], ``rolling_radius`` [m]; None: ``rolling_radius_m`` of
    ``opts.params``, else the node's default), validated (AnalysisError)."""
    from .segmentation import SegmentationConfig
    return SegmentationConfig(windows=opts.windows, trim_s=opts.trim[0],
                              trim_fraction=opts.trim[1],
                              force_threshold_n=opts.force_threshold,
                              min_speed_m_s=opts.min_speed,
                              rolling_radius_m=float(
                                  opts.rolling_radius if opts.rolling_radius is not None
                                  else node_value(opts, 'rolling_radius_m'))).validate()


def apply_tractor(opts, setup, given=()) -> None:
    """The tractor level's run options: ``opts.joint`` becomes the rear joints and
    ``opts.rolling_radius`` the rear rolling radius [m] of ``setup``, unless named in
    ``given`` (``'--joint'``, ``'--rolling-radius'``: given on the command line)."""
    if setup is None:
        return
    if '--joint' not in given and setup['joints']:
        opts.joint = ','.join(setup['joints'])
    if '--rolling-radius' not in given:
        opts.rolling_radius = setup['rolling_radius_m']


# ----------------------------------------------------------------------------- tractor level
def tractor_setup(params_path) -> Optional[dict]:
    """The tractor level of a params file (docs/tractor.md): ``None`` without a file or for
    the single-wheel case, else a dict with the validated vehicle parameters ``vehicle``, the
    rear ``joints``, the driven axles' ``power_joints`` and the rear ``rolling_radius_m``
    [m].  ParameterError for bad vehicle parameters."""
    from ..config import (NODE_NAME, is_tractor, load_params_file, validate_vehicle,
                          vehicle_parameters_from_file)
    from ..config.node import DEFAULT_ROLLING_RADIUS_M
    from ..config.params_file import NODE_FILE_NAMES
    if not params_path:
        return None
    vp = validate_vehicle(vehicle_parameters_from_file(params_path))
    if not is_tractor(vp):
        return None
    node = load_params_file(params_path, NODE_NAME, known=NODE_FILE_NAMES)
    rear = list(vp['axle.rear.joints'] or ())
    power = rear + (list(vp['axle.front.joints'] or ()) if vp['axle.front.driven'] else [])
    if vp['axle.front.driven'] and vp['axle.front.wheels'] and not vp['axle.front.joints']:
        power = []              # the front axle's input power is not measured
    r = vp['axle.rear.rolling_radius_m']
    r = float(node.get('rolling_radius_m', DEFAULT_ROLLING_RADIUS_M) if r is None else r)
    return {'vehicle': vp, 'joints': rear, 'power_joints': power, 'rolling_radius_m': r}


def tractor_header(setup, params_path) -> str:
    """The report's first line at the tractor level."""
    return (f'TRACTOR LEVEL (vehicle.kind: tractor in {params_path}): slip = rear slip '
            f'(joints {",".join(setup["joints"]) or "all"}, r = {setup["rolling_radius_m"]:g} '
            'm); net traction = the tractor\'s drawbar pull P vs the drawbar force; '
            'efficiency = tractive efficiency TE'
            + (f' (input power of {",".join(setup["power_joints"])})'
               if setup['power_joints'] else ''))


def run_models(params: Mapping[str, Any], kinds: Sequence[str], setup=None) -> dict:
    """``{kind: model}`` scored by replay: the wheel models, or with ``setup`` (the tractor
    level) the tractor with that wheel model on both axles."""
    from ..config import build_models, build_tractor
    if setup is None:
        return build_models(params, kinds=list(kinds))
    return {k: build_tractor(params, setup['vehicle'], k, setup['rolling_radius_m'])
            for k in kinds}


def run_topics_for(topics, setup=None):
    """``topics`` with the driven axles' power joints of ``setup`` (the tractor level)."""
    if setup is not None and setup['power_joints']:
        return replace(topics, power_joints=tuple(setup['power_joints']))
    return topics


# ----------------------------------------------------------------------------- replay
@dataclass
class ReplayRun:
    """One run read, segmented and scored as ``tire-traction replay`` does."""

    seg: Any                    #: analysis.segmentation.SegmentationResult
    info: Any                   #: analysis.runs.RunInfo
    result: Any                 #: analysis.scoring.Score
    warnings: List[str] = field(default_factory=list)   #: the run's and the segmenter's


def replay_run(bag, topics, cfg, models: Mapping[str, Any], setup=None,
               progress=None) -> ReplayRun:
    """Read ``bag`` (flat memory), segment it with ``cfg``, score it against ``models``.

    ``topics`` are the run's (:func:`run_topics_for` adds the tractor's power joints).
    Raises the reader's BagError (with ``warnings``), OSError, and AnalysisError when no
    pass is usable (its ``warnings``: the run's and the segmenter's)."""
    from .runs import stream_run
    from .scoring import score
    stream, info = stream_run(bag, topics, cfg, progress=progress)
    warnings = list(info.warnings)
    try:
        seg = stream.finish()
    except AnalysisError as exc:
        if not getattr(exc, 'warnings', None):
            exc.warnings = warnings
        raise
    warnings += seg.warnings
    if setup is not None and not setup['power_joints'] and seg.has_torque:
        seg.has_torque = False       # the torque seen is the rear axle's only: no TE measured
        warnings.append('no measured tractive efficiency: the front axle is driven but '
                        'axle.front.joints is not set (its input power is not measured)')
    return ReplayRun(seg, info, score(seg, models), warnings)


def replay_document(run: ReplayRun, cfg, topics, models, params_path=None, setup=None,
                    header=None) -> dict:
    """The ``tire-traction replay --json`` document of ``run`` (schema ``replay``,
    docs/json.md; ``schema_version`` first; not yet :func:`jsonable`)."""
    from ..schemas import stamp
    seg, info = run.seg, run.info
    doc = run.result.as_json()
    doc['passes'] = [{
        'pass': p.index + 1, 'skipped': p.skipped, 'reason': p.reason,
        'start_ns': p.start_ns, 'end_ns': p.end_ns, 'trim_start_ns': p.trim_start_ns,
        'trim_end_ns': p.trim_end_ns, 'samples': p.samples,
        'windows': int(p.window_force_n.size),
        'window_net_traction_n': p.window_force_n.tolist(),
        'window_slip': p.window_slip.tolist(), 'ground_speed_m_s': p.ground_speed_m_s,
        'measured_efficiency': p.efficiency} for p in seg.passes]
    doc['bag'] = info.as_dict()
    doc['options'] = {'windows': cfg.windows, 'trim_s': cfg.trim_s,
                      'trim_fraction': cfg.trim_fraction,
                      'force_threshold_n': cfg.force_threshold_n,
                      'min_speed_m_s': cfg.min_speed_m_s,
                      'rolling_radius_m': cfg.rolling_radius_m,
                      'max_gap_s': cfg.max_gap_s, 'min_pass_s': cfg.min_pass_s,
                      'align_tolerance_s': cfg.align_tolerance_s,
                      'topics': {'wheel': topics.wheel, 'ground': topics.ground,
                                 'force': topics.force}, 'joints': list(topics.joints),
                      'models': list(models), 'params': params_path}
    doc['level'] = 'tractor' if setup is not None else 'single_wheel'
    if setup is not None:
        doc['vehicle'] = {'parameters': setup['vehicle'], 'joints': setup['joints'],
                          'power_joints': setup['power_joints'],
                          'rolling_radius_m': setup['rolling_radius_m'],
                          'header': header}
    doc['warnings'] = list(run.warnings)
    return stamp('replay', doc)


# ----------------------------------------------------------------------------- calibrate
def calibrate_run(points, params: Mapping[str, Any], model: str = 'elliptic',
                  names: Optional[Sequence[str]] = None, *, cross_validate: bool = True,
                  setup=None):
    """``tire-traction calibrate``'s fit: ``model``'s ``names`` (default: its soil values)
    fitted to ``points`` (``calibration.segmentation_points`` of a segmented run); with
    ``setup`` (the tractor level) the tractor's drawbar pull.  Raises CalibrationError,
    ParameterError, ModelError as :func:`tire_traction.analysis.calibration.calibrate`."""
    from .calibration import TractorPredictor, calibrate
    predictor = (TractorPredictor(params, setup['vehicle'], model)
                 if setup is not None else None)
    return calibrate(points, params, model, names, cross_validate=cross_validate,
                     predictor=predictor)


def calibrate_document(res, seg, info, params_path=None, setup=None, out=None) -> dict:
    """The ``tire-traction calibrate --json`` document (schema ``calibrate``, docs/json.md;
    ``schema_version`` first; not yet :func:`jsonable`) of the fit ``res`` on the segmented
    run ``seg`` read with ``info``; ``out``: the params YAML written beside it (or None)."""
    from ..schemas import stamp

    def loo(i):
        return None if res.predicted_cv is None else res.predicted_cv[i]
    return stamp("calibrate", {
        "model": res.model, "fit": list(res.fit_names),
        "parameters": {n: {"unit": fp.unit, "initial": fp.initial, "value": fp.value,
                           "stderr": fp.stderr, "ci95": [fp.ci_low, fp.ci_high],
                           "bounds": [fp.lower_bound, fp.upper_bound],
                           "at_bound": fp.at_bound, "determined": fp.determined}
                       for n, fp in res.parameters.items()},
        "correlation": (None if res.correlation is None else
                        {a: {b: res.correlation[i, j] for j, b in enumerate(res.fit_names)}
                         for i, a in enumerate(res.fit_names)}),
        "goodness_of_fit": {"before": res.before, "fitted": res.after,
                            "leave_one_out": res.cross_validated},
        "chi2": res.chi2, "dof": res.dof, "s2": res.s2, "t_quantile": res.t_quantile,
        "ill_posed": res.ill_posed, "success": res.success, "message": res.message,
        "evaluations": res.nfev,
        "points": [{"pass": p.index + 1, "slip": res.slip[i],
                    "measured_net_traction_n": res.data[i], "standard_error_n": res.se[i],
                    "n": int(res.n[i]), "predicted_before_n": res.predicted_before[i],
                    "predicted_fitted_n": res.predicted_after[i],
                    "predicted_leave_one_out_n": loo(i)}
                   for i, p in enumerate(seg.points)],
        "level": "tractor" if setup is not None else "single_wheel",
        "params": params_path, "out": out, "warnings": list(res.warnings),
        "bag": info.as_dict()})
