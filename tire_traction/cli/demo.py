"""``make run``: the end-to-end main job.

1. start the estimator as a second process (``python -m tire_traction.estimator``, the entry
   point), logging to ``OUT/log/``, reliable input QoS (depth 5000) and ``use_sim_time``;
2. play ``bags/plowing_u650`` into it faster than real time (``--rate 10``, ``--clock``);
3. wait until its log holds every input message, stop it (SIGINT, clean MCAP close);
4. score the original bag and the node's own log with the replay tool and print the report
   of the log; the scores must be equal (exit 1 otherwise), and the message counts too.

Outputs go under ``--out`` (default ``./out/run-<timestamp>``), never overwritten.

``--bag`` takes a directory or the name of a bundled bag: ``plowing`` (the default,
``bags/plowing_u650``) or ``mfwd`` (``bags/mfwd_tractor``, the synthetic MFWD tractor with
four wheel joints, run with ``config/mfwd_tractor.yaml`` unless ``--params`` is given: the
node runs in tractor mode and the replay scores the tractor level; ``make run-tractor``).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

from .common import ArgumentParser, Number, Outputs, add_number, command, error, load_model_params

PROG = 'demo'
INPUTS = ('/wheel_speed', '/ground_speed', '/drawbar_force')
RATE = Number(float, 0.0, 100.0, lo_open=True)        #: --rate: playback speed factor
TIMEOUT = Number(float, 0.0, 86400.0, lo_open=True, unit='s')
#: --bag NAME -> (bundled bag, bundled params file or None)
BUNDLED = {'plowing': ('plowing_u650', None), 'mfwd': ('mfwd_tractor', 'mfwd_tractor.yaml')}


def _parse(argv):
    p = ArgumentParser(prog='demo', description='Play bags/plowing_u650 into a live '
                                'estimator, then score its own MCAP log with the replay tool.')
    p.add_argument('--bag', default=None,
                   help='rosbag2 directory to play, or a bundled bag: '
                        + ', '.join(f'{k} (bags/{v[0]})' for k, v in BUNDLED.items())
                        + ' (default plowing; mfwd runs with config/mfwd_tractor.yaml)')
    add_number(p, '--rate', type=RATE, default=10.0,
               help="playback rate (default 10; at 20 the node's arrival-order skew "
                    "exceeds the replay's 10 s reorder horizon on this machine)")
    p.add_argument('--out', default=None, help='output dir (default ./out/run-<timestamp>); '
                   'must not exist, removed again when the demo is stopped or fails on '
                   'an exception')
    p.add_argument('--params', default=None, help='params YAML for the estimator and replay')
    add_number(p, '--timeout', type=TIMEOUT, default=300.0, metavar='S',
               help='wait at most this long for the log to hold every input [s] '
                    '(default 300)')
    return p.parse_args(argv)


def _log_counts(log_root: Path):
    import yaml
    runs = sorted(log_root.glob('*/metadata.yaml'))
    if not runs:
        return None, {}
    meta = yaml.safe_load(runs[-1].read_text())['rosbag2_bagfile_information']
    return runs[-1].parent, {t['topic_metadata']['name']: t['message_count']
                             for t in meta['topics_with_message_count']}


@command(PROG)
def main(argv=None) -> int:
    try:
        a = _parse(sys.argv[1:] if argv is None else list(argv))
    except SystemExit as exc:
        return int(exc.code or 0)
    out = Path(a.out or f'out/run-{_dt.datetime.now().strftime("%Y%m%d-%H%M%S")}')
    if a.bag is None:
        a.bag = 'plowing'
    if a.bag in BUNDLED and not Path(a.bag).exists():
        from tire_traction.resources import bag_path, config_path
        name, cfg = BUNDLED[a.bag]
        try:
            a.bag = str(bag_path(name))
            if cfg and a.params is None:
                a.params = str(config_path(cfg))
        except FileNotFoundError as exc:
            return error(PROG, exc)
    outs = Outputs(False, {'--bag': a.bag, '--params': a.params})
    outs.directory('--out', out, fresh=True)
    outs.check()
    # every input first: the bag readable, the params file valid; then the run directory
    from tire_traction.bagio import BagError, BagReader
    from tire_traction.errors import ParameterError

    try:
        with BagReader(a.bag) as bag:
            bag_counts = {t.name: t.count for t in bag.topics.values()}
    except (BagError, OSError) as exc:
        return error(PROG, f'--bag {a.bag}: {exc}')
    try:
        if a.params:
            load_model_params(a.params)
    except (ParameterError, OSError) as exc:
        return error(PROG, f'--params: {exc}')
    with outs:
        outs.reserve()
        rc = _run(a, out, bag_counts)
        outs.commit()           # the run happened: its outputs are kept, also when rc is 1
        return rc


def _run(a, out, bag_counts) -> int:
    env = dict(os.environ)
    env.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 232)))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    log_root = out / 'log'
    cmd = [sys.executable, '-m', 'tire_traction.estimator', '--ros-args',
           '-p', f'log_dir:={log_root}', '-p', 'qos_reliability:=reliable',
           '-p', 'qos_depth:=5000', '-p', 'use_sim_time:=true']
    if a.params:
        cmd[4:4] = ['--params-file', a.params]
    est_log = open(out / 'estimator.log', 'w')
    print(f'demo: estimator: {" ".join(cmd[2:])}', flush=True)
    proc = subprocess.Popen(cmd, env=env, stdout=est_log, stderr=subprocess.STDOUT)
    rc = 0
    try:
        from tire_traction.cli import play
        t0 = time.monotonic()
        prc = play.main([a.bag, '--rate', str(a.rate), '--clock', '--wait-subscribers', '1',
                         '--wait-timeout', '30', '--qos-depth', '5000'], nested=True)
        if prc != 0:
            print('demo: error: play failed', file=sys.stderr)
            return 1
        print(f'demo: played in {time.monotonic() - t0:.1f} s', flush=True)
        end = time.monotonic() + a.timeout
        while time.monotonic() < end:      # the log's metadata is rewritten every second
            run, counts = _log_counts(log_root)
            if all(counts.get(t, -1) >= bag_counts.get(t, 0) for t in INPUTS if t in bag_counts):
                break
            if proc.poll() is not None:
                break
            time.sleep(0.5)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        est_log.close()
    run, counts = _log_counts(log_root)
    if run is None:
        print('demo: error: the estimator wrote no log (see estimator.log)', file=sys.stderr)
        return 1
    print(f'demo: estimator log {run}')
    lost = {t: (bag_counts[t], counts.get(t, 0)) for t in INPUTS
            if t in bag_counts and counts.get(t, 0) != bag_counts[t]}
    for t in INPUTS:
        if t in bag_counts:
            print(f'demo:   {t}: bag {bag_counts[t]}, logged {counts.get(t, 0)}')
    for t, c in sorted(counts.items()):
        if t not in INPUTS:
            print(f'demo:   {t}: {c}')
    from tire_traction.cli import replay
    extra = ['--params', a.params] if a.params else []
    r1 = replay.main([a.bag, '--json', str(out / 'bag_scores.json'), '--quiet', *extra])
    print('demo: === replay of the estimator\'s own log ===', flush=True)
    r2 = replay.main([str(run), '--json', str(out / 'log_scores.json'), '--plot',
                      str(out / 'figures.png'), *extra])
    if r1 != 0 or r2 != 0:
        print(f'demo: error: replay exit codes {r1} (bag), {r2} (log)', file=sys.stderr)
        return 1
    s1 = json.loads((out / 'bag_scores.json').read_text())
    s2 = json.loads((out / 'log_scores.json').read_text())
    same = _scores(s1) == _scores(s2)
    if lost:
        print(f'demo: error: messages lost {lost}', file=sys.stderr)
        rc = 1
    if same:
        print('demo: scores of the node\'s log equal those of the original bag')
    else:
        print('demo: error: scores of the log differ from those of the bag', file=sys.stderr)
        rc = 1
    print(f'demo: outputs in {out}')
    return rc


def _scores(doc):
    """The parts of a replay JSON that are scores (drop paths and timings)."""
    if isinstance(doc, dict):
        return {k: _scores(v) for k, v in doc.items()
                if k not in ('bag', 'path', 'input', 'elapsed_s', 'generated', 'warnings',
                             'created', 'timing', 'read', 'source')}
    if isinstance(doc, list):
        return [_scores(v) for v in doc]
    return doc


if __name__ == '__main__':
    sys.exit(main())
