"""``tire-traction replay BAG`` / ``ros2 run tire_traction replay BAG``: score the model on a
recorded field run.

Reads the run (:mod:`tire_traction.analysis.runs`, streaming), segments it into passes and
n_i-window points (:mod:`tire_traction.analysis.segmentation`), predicts each point's net
traction with each model and scores them with the Schunn–Wallach measures
(:mod:`tire_traction.analysis.scoring`) in the layout of the paper's table 5. The efficiency
half of table 5 is produced only when the wheel JointState carries ``effort`` (axle torque).

With ``--params FILE`` setting ``vehicle.kind: tractor`` the run is scored at the tractor
level (docs/tractor.md): the slip is the rear slip (the ``axle.rear.joints``' mean, unless
``--joint`` is given; the rear rolling radius unless ``--rolling-radius`` is), each model is
the tractor with that wheel model on both axles, its "net traction" is the predicted drawbar
pull P (fixed point of the weight transfer) scored against the drawbar force, and its
efficiency is the tractive efficiency TE against F v / sum(T omega) over the driven axles'
joints.  The report says so in its first line.

Exit codes: 0 scored; 2 bad input (missing topic, wrong type, empty / unreadable / not a
bag, no usable pass, bad parameters, existing output without ``--force``). Warnings (e.g. a
truncated MCAP scored up to the damage) go to stderr and into the JSON's ``warnings``; when
the run fails, the warnings that explain it are printed before the error.
See docs/replay.md.
"""

import csv
import json
import math
import sys

import numpy as np

from tire_traction.analysis.runscore import parse_models

from .common import (ArgumentParser, Outputs, add_run_arguments, command, error, jsonable,
                     load_model_params, run_topics, segmentation_config, strip_ros_args,
                     vehicle_header, vehicle_setup, warn)

__all__ = ['main', 'format_report']

PROG = 'tire-traction replay'


def _parser():
    ap = ArgumentParser(
        prog=PROG,
        description='Score the traction model on a recorded field run (rosbag2 dir or .mcap): '
                    'per-pass points as in the paper\'s table 2 and the Schunn-Wallach '
                    'goodness of fit as in table 5.')
    ap.add_argument('bag', help='rosbag2 directory (mcap or sqlite3 storage) or a .mcap file')
    ap.add_argument('--params', metavar='FILE',
                    help='ROS 2 params YAML for the model (a node params file works too; with '
                         'vehicle.kind: tractor the run is scored at the tractor level, '
                         'docs/tractor.md)')
    ap.add_argument('--models', default='constant,elliptic',
                    help='comma-separated models among constant, elliptic (the paper\'s two '
                         'tyre deformation models), brixius, wismer_luth (empirical '
                         'baselines), or all (default: constant,elliptic)')
    ap.add_argument('--json', metavar='FILE', help='write the points and metrics as JSON')
    ap.add_argument('--csv', metavar='FILE', help='write the per-pass points as CSV')
    ap.add_argument('--plot', metavar='FILE.png', help='draw fig. 6 and fig. 7 to a PNG')
    add_run_arguments(ap)
    ap.add_argument('--force', action='store_true', help='overwrite existing output files')
    ap.add_argument('--quiet', action='store_true', help='print no tables')
    return ap


# ----------------------------------------------------------------------------- output
def _f(x, fmt):
    return '—' if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def format_report(result, seg, info, cfg, header=None):
    """The printed report: table 2's layout with the predictions, then table 5's
    (``header``: a first line, e.g. the tractor level's)."""
    kinds = result.models
    lines = [header] if header else []
    lines.append(f'{info.path}: {info.messages_read} messages read'
                 + (f' (rosbag2 {info.compression} compression)'
                    if getattr(info, 'compression', '') else '')
                 + (' (TRUNCATED: scored up to the damage)' if info.truncated else ''))
    lines.append(f'{len(seg.passes)} pass(es) found, {len(seg.points)} usable; '
                 f'n_i = {cfg.windows} windows per pass, trim '
                 + (f'{cfg.trim_fraction * 100:g} % ' if cfg.trim_fraction
                    else f'{cfg.trim_s:g} s ')
                 + 'at each end')
    lines.append('')
    lines.append('Measured net traction per pass (cf. table 2) and predictions')
    hdr = (f'{"pass":>4} {"slip %":>7} {"mean kN":>8} {"SE kN":>7} {"CI95 kN":>8} {"n":>2} '
           + ' '.join(f'{k + " kN":>12}' for k in kinds))
    if seg.has_torque:
        hdr += f' {"eta meas":>8}'
    lines.append(hdr)
    pi = 0
    for p in seg.passes:
        if p.skipped:
            lines.append(f'{p.index + 1:>4}  skipped: {p.reason}')
            continue
        pt = result.points[pi]
        pi += 1
        row = (f'{p.index + 1:>4} {pt.slip * 100:7.2f} {pt.measured_net_traction_n / 1e3:8.4f} '
               f'{pt.standard_error_n / 1e3:7.4f} {pt.ci95_halfwidth_n / 1e3:8.4f} '
               f'{pt.n:>2} '
               + ' '.join(f'{pt.predicted_net_traction_n[k] / 1e3:12.4f}' for k in kinds))
        if seg.has_torque:
            row += f' {_f(p.efficiency, "8.4f")}'
        lines.append(row)
    lines.append('')
    lines.append('Goodness of fit (Schunn & Wallach; layout of table 5)')
    eff = result.efficiency_metrics
    cols = [f'force {k}' for k in kinds] + ([f'eff. {k}' for k in kinds] if eff else [])
    lines.append(f'{"":10}' + ''.join(f'{c:>18}' for c in cols))
    rows = [('r²', 'r2', '.3f', 1), ('Pw95CI %', 'pw95ci_percent', '.1f', 1),
            ('MAD', 'mad', '.3f', 1e3), ('RMSD', 'rmsd', '.3f', 1e3),
            ('MSAD', 'msad', '.3f', 1), ('RMSSD', 'rmssd', '.3f', 1)]
    undefined = {}
    for label, key, fmt, div in rows:
        vals = [getattr(result.metrics[k], key) for k in kinds]
        cells = [_f(v / div if v is not None else None, fmt) for v in vals]
        for k in kinds:
            why = result.metrics[k].undefined.get(key)
            if why:
                undefined.setdefault(why, []).append(key)
        if eff:
            cells += [_f(getattr(eff[k], key), '.4f' if div != 1 else fmt) for k in kinds]
        unit = ' kN' if div != 1 else ''
        lines.append(f'{label + unit:10}' + ''.join(f'{c:>18}' for c in cells))
    for why, keys in undefined.items():
        lines.append(f'(— undefined: {", ".join(dict.fromkeys(keys))}: {why})')
    if result.efficiency_points is None:
        lines.append('(efficiency half of table 5 omitted: no axle torque in the bag)')
    return '\n'.join(lines)


def _write_csv(f, result):
    """The per-pass points as CSV into the open file ``f``."""
    kinds = result.models
    eff = {e.pass_number: e for e in (result.efficiency_points or [])}
    w = csv.writer(f)
    head = ['pass', 'slip', 'measured_net_traction_n', 'standard_error_n',
            'ci95_halfwidth_n', 'n'] + [f'predicted_net_traction_n_{k}' for k in kinds]
    if result.efficiency_points is not None:
        head += ['measured_efficiency', 'efficiency_standard_error'] \
            + [f'predicted_efficiency_{k}' for k in kinds]
    w.writerow(head)
    for p in result.points:
        row = [p.pass_number, repr(p.slip), repr(p.measured_net_traction_n),
               repr(p.standard_error_n), repr(p.ci95_halfwidth_n), p.n] \
            + [repr(p.predicted_net_traction_n[k]) for k in kinds]
        if result.efficiency_points is not None:
            e = eff.get(p.pass_number)
            row += ([repr(e.measured_efficiency), repr(e.standard_error)]
                    + [repr(e.predicted_efficiency[k]) for k in kinds]) if e \
                else [''] * (2 + len(kinds))
        w.writerow(row)


def _plot(path, result, models, tractor=False):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    s = np.linspace(0.0, 0.35, 141)
    fig, (a6, a7) = plt.subplots(1, 2, figsize=(12, 4.8))
    pts = result.points
    if pts:
        a6.errorbar([p.slip * 100 for p in pts],
                    [p.measured_net_traction_n / 1e3 for p in pts],
                    yerr=[p.ci95_halfwidth_n / 1e3 for p in pts], fmt='ko', capsize=3,
                    label='measured (95 % CI)')
    for k, m in models.items():
        label = f'{k} cross-section' if getattr(m, 'contact', None) is not None else k
        a6.plot(s * 100, np.asarray(m.net_traction(s)) / 1e3, label=label)
        a7.plot(s * 100, np.asarray(m.efficiency(s)), label=label)
    eff = result.efficiency_points
    if eff:
        a7.errorbar([e.slip * 100 for e in eff], [e.measured_efficiency for e in eff],
                    yerr=[e.ci95_halfwidth for e in eff], fmt='ko', capsize=3,
                    label='measured (95 % CI)')
    else:
        a7.text(0.5, 0.05, 'no measured efficiency (no torque in the bag)',
                transform=a7.transAxes, ha='center', fontsize=8, color='0.4')
    if tractor:
        a6.set(xlabel='rear wheel slip [%]', ylabel='drawbar pull [kN]',
               title='Tractor – drawbar pull')
        a7.set(xlabel='rear wheel slip [%]', ylabel='tractive efficiency [-]',
               title='Tractor – tractive efficiency', ylim=(0, 1))
    else:
        a6.set(xlabel='wheel slip [%]', ylabel='net traction force [kN]',
               title='Fig. 6 – traction force')
        a7.set(xlabel='wheel slip [%]', ylabel='traction efficiency [-]',
               title='Fig. 7 – traction efficiency', ylim=(0, 1))
    for a in (a6, a7):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ----------------------------------------------------------------------------- main
@command(PROG)
def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    argv = strip_ros_args(argv)
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)

    outs = Outputs(args.force, {'BAG': args.bag, '--params': args.params})
    outs.file('--json', args.json)
    outs.file('--csv', args.csv)
    outs.file('--plot', args.plot, plot=True)
    outs.check()
    with outs:
        return _run(args, argv, outs)


def _run(args, argv, outs) -> int:
    from tire_traction.analysis.runscore import (replay_document, replay_run, run_models,
                                                 run_topics_for)
    from tire_traction.bagio import BagError
    from tire_traction.errors import AnalysisError, ModelError, ParameterError

    # model first: a bad parameter file should fail before a long read
    try:
        kinds = parse_models(args.models)
        p = load_model_params(args.params)
        setup = vehicle_setup(args, argv)
        models = run_models(p, kinds, setup)
    except (ParameterError, ModelError, OSError) as exc:
        return error(PROG, f'parameters: {exc}' if not isinstance(exc, ModelError)
                     or exc.name != '--models' else exc)

    try:
        cfg = segmentation_config(args)
        topics = run_topics_for(run_topics(args), setup)
    except AnalysisError as exc:
        return error(PROG, exc)

    outs.reserve()                 # every input checked: an unwritable place fails now
    try:
        run = replay_run(args.bag, topics, cfg, models, setup)
    except BagError as exc:
        return error(PROG, exc, getattr(exc, 'warnings', ()))
    except OSError as exc:
        return error(PROG, f'{args.bag}: {exc}')
    except AnalysisError as exc:   # its warnings: the run's and the segmenter's
        return error(PROG, f'{args.bag}: {exc}', getattr(exc, 'warnings', ()))
    for w in run.warnings:
        warn(PROG, w)

    result = run.result
    header = vehicle_header(setup, args.params) if setup is not None else None
    if not args.quiet:
        print(format_report(result, run.seg, run.info, cfg, header))

    if args.json:
        doc = jsonable(replay_document(run, cfg, topics, models, args.params, setup, header))
        with outs.open('--json') as f:
            json.dump(doc, f, indent=2)
            f.write('\n')
    if args.csv:
        with outs.open('--csv', newline='') as f:
            _write_csv(f, result)
    if args.plot:
        with outs.writing('--plot') as path:
            _plot(path, result, models, tractor=setup is not None)
    outs.commit()
    return 0


if __name__ == '__main__':
    sys.exit(main())
