#!/usr/bin/env python3
"""``make soak``: the issue-6 burst case — 3 topics x 1 kHz for 60 s into a live estimator with
logging on. Every message sent must be received and logged (counts equal, read back from the
MCAP log on disk) → exit 0, else exit 1. Memory: RSS sampled every second; start / middle /
end / peak are reported.

    python bench/soak.py [--seconds 60] [--rate 1000] [--log-dir DIR] [--json PATH]

From a test::

    from soak import run_soak          # with bench/ on sys.path
    r = run_soak(seconds=2, rate_hz=1000, log_dir=tmp_path)
    assert r['ok'], r
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import run_bench as rb  # noqa: E402  (sets ROS_DOMAIN_ID / discovery range before rclpy.init)


def count_logged(bag_dir: str) -> dict:
    """Messages per topic in the run's MCAP file(s), read back from disk."""
    from mcap.reader import NonSeekingReader
    counts = {}
    for p in sorted(Path(bag_dir).glob('*.mcap')):
        with open(p, 'rb') as f:
            for _schema, channel, _msg in NonSeekingReader(f).iter_messages(log_time_order=False):
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def run_soak(seconds: float = 60.0, rate_hz: float = 1000.0, log_dir=None,
             executor: str = 'events', reliability: str = 'reliable', depth: int = 1000) -> dict:
    """Publish 3 topics x ``rate_hz`` for ``seconds`` into a TractionEstimator (logging to
    ``log_dir``, a temp dir if None) in this process; return counts and RSS figures.

    ``ok`` is True when sent x 3 == received == logged (inputs, read back from the log).
    """
    own_dir = log_dir is None
    log_dir = Path(tempfile.mkdtemp(prefix='tt_soak_') if own_dir else log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    rss = [(0.0, rb.rss_kb())]
    rig = rb.Rig('estimator', executor, reliability, depth, log_dir=log_dir)
    bag = None
    try:
        if not rig.wait_connected(10.0):
            return dict(ok=False, reason='no discovery between source and estimator')
        rss.append((0.0, rb.rss_kb()))
        src = rb.Source(rig.pubs, rig.cdr, rate_hz, seconds)
        src.run(on_second=lambda t: rss.append((t, rb.rss_kb())))
        lag = 3 * src.sent - rig.received_inputs()
        rig.wait_quiet(src.sent, timeout=10.0, settle=0.5)
        received = rig.received_inputs()
        core = rig.node.core
        per_topic_rx = {core.input_stats(k).topic: core.input_stats(k).count
                        for k in rb.INPUT_KEYS}
        predictions = rig.sink_count
        log_status = {k.key: k.value for st in rig.node.diagnostics().status
                      if st.name.endswith(': logging') for k in st.values}
        log_error = rig.node.log_error
        bag = rig.node.log_path
        rss.append((src.elapsed, rb.rss_kb()))
    finally:
        rig.close()          # closes the MCAP log (summary, footer, final metadata.yaml)
    on_disk = count_logged(bag) if bag else {}
    logged = sum(on_disk.get(t, 0) for t in rb.TOPICS)
    sent = 3 * src.sent
    vals = [kb for _, kb in rss[1:]]
    mid = rss[1 + len(rss[1:]) // 2][1]
    out = dict(
        ok=(sent == received == logged and log_error is None),
        seconds=seconds, rate_hz=rate_hz,
        achieved_rate_hz=src.sent / src.elapsed if src.elapsed else 0,
        sent=sent, received=received, logged=logged, predictions=predictions,
        expected_predictions=src.sent, per_topic_received=per_topic_rx, per_topic_logged=on_disk,
        log_status=log_status, backlog_at_end=lag, log_error=log_error, log_path=bag,
        rss_kb_before=rss[0][1], rss_kb_start=rss[1][1], rss_kb_middle=mid, rss_kb_end=rss[-1][1],
        rss_kb_peak=max(vals), rss_growth_middle_to_end_kb=rss[-1][1] - mid,
        rss_samples=[(round(t, 1), kb) for t, kb in rss],
        executor=executor, reliability=reliability, depth=depth)
    if own_dir:
        import shutil
        shutil.rmtree(log_dir, ignore_errors=True)
        out['log_path'] = None
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='soak.py', description=__doc__.split('\n\n')[0])
    ap.add_argument('--seconds', type=float, default=60.0, help='duration (default 60 s)')
    ap.add_argument('--rate', type=float, default=1000.0, help='per-topic rate (default 1000 Hz)')
    ap.add_argument('--log-dir', default=None, help='keep the MCAP log here (default: a temp '
                    'dir, removed)')
    ap.add_argument('--executor', choices=('events', 'single'), default='events')
    ap.add_argument('--reliability', choices=('reliable', 'best_effort'), default='reliable')
    ap.add_argument('--depth', type=int, default=1000)
    ap.add_argument('--json', default=None, metavar='PATH', help='also write the result as JSON')
    a = ap.parse_args(argv)
    print(f'soak: 3 topics x {a.rate:g} Hz for {a.seconds:g} s into the estimator (logging on, '
          f'executor {a.executor}, {a.reliability} depth {a.depth}) ...', flush=True)
    r = run_soak(a.seconds, a.rate, a.log_dir, a.executor, a.reliability, a.depth)
    r['machine'] = rb.machine_info()
    if 'sent' not in r:
        print(f'soak: FAILED: {r.get("reason")}')
        return 1
    print(f'sent {r["sent"]}, received {r["received"]}, logged {r["logged"]} (read back from '
          f'the MCAP), predictions {r["predictions"]}/{r["expected_predictions"]}; achieved '
          f'{r["achieved_rate_hz"]:.0f} Hz/topic; backlog when the source stopped '
          f'{r["backlog_at_end"]}')
    print(f'RSS: start {r["rss_kb_start"] / 1024:.1f} MiB, middle {r["rss_kb_middle"] / 1024:.1f}'
          f' MiB, end {r["rss_kb_end"] / 1024:.1f} MiB, peak {r["rss_kb_peak"] / 1024:.1f} MiB '
          f'(growth middle→end {r["rss_growth_middle_to_end_kb"] / 1024:+.1f} MiB)')
    if r['log_error']:
        print(f'log error: {r["log_error"]}')
    print('soak: ' + ('PASS (counts equal)' if r['ok'] else 'FAIL (counts differ)'))
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(r, f, indent=2, default=str)
            f.write('\n')
        print(f'written to {a.json}')
    return 0 if r['ok'] else 1


if __name__ == '__main__':
    sys.exit(main())
