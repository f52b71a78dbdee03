"""The ``tire-traction season`` benchmarks of ``make bench`` (bench/run_bench.py; docs/season.md,
bench/README.md):

* ``season_jobs``: the same 8 bags of the synthetic season (make-bag --kind season, 2 days)
  scored by 2 local workers against 1 (``--jobs 2`` against ``--jobs 1``: the engine's
  ``run_season``, the bags' work only, each trial with cold per-worker model caches),
  interleaved; target speed-up >= 1.6 on 2 cores;
* ``season_dask``: the same bags on a local Dask cluster (``dask scheduler`` + ``dask worker
  --nworkers 2 --nthreads 1`` on 127.0.0.1, started here) against the 2-process pool,
  interleaved; target wall time <= 1.2x the pool's;
* ``season_per_bag``: a bag's share of a whole ``tire-traction season`` process (``--jobs 1
  --calibrate none``: replay's work, start-up, summaries and the report included) against
  one ``tire-traction replay BAG`` process on the same bags (start-up included); target <= 1;
* ``season_scaling``: many small bags (one 3-pass run linked under N names), whole season
  processes at N = 10, 100, 1000 (``--quick``: 10, 30, 100) with ``--jobs`` = the cores;
  the cost per bag [s] at each N, the ratio of the largest N's to the middle one's (target
  <= 1.2: linear).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from statistics import median

ROOT = Path(__file__).resolve().parents[1]
MFWD = str(ROOT / 'config' / 'mfwd_tractor.yaml')


def _env():
    env = dict(os.environ)
    env['PYTHONPATH'] = str(ROOT) + (os.pathsep + env['PYTHONPATH']
                                     if env.get('PYTHONPATH') else '')
    return env


def _season_bags(cfg) -> Path:
    d = cfg.tmp / 'season_bags'
    if not d.exists():
        from tire_traction.synth.season import write_season
        write_season(d, days=2)
    return d


def _tasks(bags: Path):
    from tire_traction.season import BagTask, discover
    from tire_traction.season.work import RUN_OPTION_DEFAULTS, file_digest
    out = []
    for i, e in enumerate(discover([bags])):
        par = MFWD if e.tractor == 'mfwd' else None
        out.append((i, BagTask(bag=e.path, params=par, params_digest=file_digest(par),
                               options=dict(RUN_OPTION_DEFAULTS), labels=dict(e.labels))))
    return out


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _timed_run(tasks, cpu=None, **kw) -> float:
    """Wall time [s] of the season's work on ``tasks``; ``cpu``: a list that gets the CPU
    time [s] of this process and its (local pool) children."""
    from tire_traction.season import work
    from tire_traction.season.engine import run_season
    work._MODELS.clear()              # every trial starts with cold model caches
    got = {}
    c0, t0 = _cpu(), time.perf_counter()
    run_season(tasks, lambda i, r: got.__setitem__(i, r), **kw)
    dt = time.perf_counter() - t0
    if cpu is not None:
        cpu.append(_cpu() - c0)
    bad = [r['error'] for r in got.values() if r['status'] != 'ok']
    if len(got) != len(tasks) or bad:
        raise RuntimeError(f'season bench: {len(got)} of {len(tasks)} results; {bad[:2]}')
    return dt


def bench_season_jobs(cfg):
    tasks = _tasks(_season_bags(cfg))
    _timed_run(tasks, jobs=1)                         # warm the page cache and imports
    t1, t2, c1, c2 = [], [], [], []
    load0 = os.getloadavg()
    for rep in range(cfg.repeats):
        steps = [(1, t1, c1), (2, t2, c2)] if rep % 2 == 0 else [(2, t2, c2), (1, t1, c1)]
        for jobs, acc, cpu in steps:
            acc.append(_timed_run(tasks, cpu=cpu, jobs=jobs))
        print(f'    repeat {rep + 1}: --jobs 1 {t1[-1]:.2f} s (CPU {c1[-1]:.2f} s), --jobs 2 '
              f'{t2[-1]:.2f} s (CPU {c2[-1]:.2f} s): {t1[-1] / t2[-1]:.2f}x', flush=True)
    ratios = [a / b for a, b in zip(t1, t2)]
    r = median(t1) / median(t2)
    cores = len(os.sched_getaffinity(0))
    # the CPU the machine gave the in-process run (1.0: a whole core to itself)
    share = median(c / t for c, t in zip(c1, t1))
    return [dict(name='season_jobs', what=f'season: {len(tasks)} bags of the synthetic season '
                 f'scored by 2 local workers (speed-up over 1; CPU {median(c2):.2f} s against '
                 f'{median(c1):.2f} s; the 1-worker run got {share:.2f} of a core, load '
                 f'{load0[0]:.1f} on {cores} cores)', value=median(t2), unit='s',
                 baseline=median(t1), baseline_what='--jobs 1 (in-process), same bags',
                 ratio=r, target='>= 1.6 (speed-up)', passed=r >= 1.6,
                 extra=dict(ratio_min=min(ratios), ratio_max=max(ratios),
                            per_bag_jobs1_s=median(t1) / len(tasks),
                            cpu_jobs1_s=median(c1), cpu_jobs2_s=median(c2),
                            cpu_ratio=median(c2) / median(c1), core_share_jobs1=share,
                            loadavg_start=load0, loadavg_end=os.getloadavg(), cores=cores),
                 samples=dict(jobs1_s=t1, jobs2_s=t2, ratios=ratios, cpu1_s=c1, cpu2_s=c2))]


def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


def bench_season_dask(cfg):
    from distributed import Client
    tasks = _tasks(_season_bags(cfg))
    dask = str(Path(sys.executable).with_name('dask'))
    sf = cfg.tmp / 'scheduler.json'
    procs = []
    try:
        procs.append(subprocess.Popen([dask, 'scheduler', '--host', '127.0.0.1', '--port', '0',
                                       '--no-dashboard', '--scheduler-file', str(sf)],
                                      env=_env(), cwd=cfg.tmp, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        t_end = time.monotonic() + 60
        while not (sf.exists() and sf.read_text().strip()):
            if time.monotonic() > t_end:
                raise RuntimeError('dask scheduler: no scheduler file after 60 s')
            time.sleep(0.1)
        address = json.loads(sf.read_text())['address']
        procs.append(subprocess.Popen([dask, 'worker', address, '--nworkers', '2',
                                       '--nthreads', '1', '--no-dashboard',
                                       '--local-directory', str(cfg.tmp / 'dask')],
                                      env=_env(), cwd=cfg.tmp, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        with Client(address, timeout=30, set_as_default=False) as client:
            client.wait_for_workers(2, timeout=60)
            _timed_run(tasks, client=client)          # warm the workers' imports
            _timed_run(tasks, jobs=2)
            td, tp = [], []
            for rep in range(cfg.repeats):
                steps = [('dask', td), ('pool', tp)]
                if rep % 2:
                    steps.reverse()
                for kind, acc in steps:
                    acc.append(_timed_run(tasks, client=client) if kind == 'dask'
                               else _timed_run(tasks, jobs=2))
                print(f'    repeat {rep + 1}: dask {td[-1]:.2f} s, pool {tp[-1]:.2f} s',
                      flush=True)
    finally:
        for p in reversed(procs):
            _stop(p)
    ratios = [a / b for a, b in zip(td, tp)]
    r = median(td) / median(tp)
    return [dict(name='season_dask', what=f'season: {len(tasks)} bags on a local Dask cluster '
                 '(2 worker processes, 1 thread each), wall time', value=median(td), unit='s',
                 baseline=median(tp), baseline_what='the local pool, --jobs 2, same bags',
                 ratio=r, target='<= 1.2', passed=r <= 1.2,
                 extra=dict(ratio_min=min(ratios), ratio_max=max(ratios)),
                 samples=dict(dask_s=td, pool_s=tp, ratios=ratios))]


def _wall(argv) -> float:
    t0 = time.perf_counter()
    p = subprocess.run(argv, env=_env(), capture_output=True, text=True, timeout=7200)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f'{" ".join(argv[:4])} ... exited {p.returncode}: '
                           f'{p.stderr[-2000:]}')
    return dt


def bench_season_per_bag(cfg):
    from tire_traction.season import discover
    bags = _season_bags(cfg)
    entries = [(e.path, MFWD if e.tractor == 'mfwd' else None) for e in discover([bags])]
    cli = [sys.executable, '-m', 'tire_traction.cli']
    ts, tr = [], []
    for rep in range(cfg.repeats):
        out = cfg.tmp / f'season_per_bag_{rep}'
        season = cli + ['season', str(bags), '--tractor-params', f'mfwd={MFWD}', '--jobs', '1',
                        '--calibrate', 'none', '--out', str(out)]
        replays = [cli + ['replay', b, '--quiet'] + (['--params', p] if p else [])
                   for b, p in entries]
        steps = [('season', season), ('replay', replays)]
        if rep % 2:
            steps.reverse()
        for kind, argv in steps:
            if kind == 'season':
                ts.append(_wall(argv) / len(entries))
            else:
                tr.append(median(_wall(a) for a in argv))
        print(f'    repeat {rep + 1}: season {ts[-1]:.3f} s per bag, one replay process '
              f'{tr[-1]:.3f} s', flush=True)
    r = median(ts) / median(tr)
    return [dict(name='season_per_bag', what=f'season: a bag\'s share of one season process '
                 f'({len(entries)} bags, --jobs 1, replay\'s work, report included)',
                 value=median(ts), unit='s', baseline=median(tr),
                 baseline_what='one tire-traction replay process per bag (median over the '
                               'bags), start-up included', ratio=r, target='<= 1.0',
                 passed=r <= 1.0, samples=dict(season_per_bag_s=ts, replay_s=tr))]


def _small_bags(cfg, n: int) -> Path:
    """``n`` links of one 3-pass single-wheel run under distinct names."""
    import shutil
    src = cfg.tmp / 'small_src'
    if not src.exists():
        from tire_traction.synth.plowing import write_bag
        from tire_traction.synth.soil_runs import SOIL_A, soil_run
        run = soil_run(SOIL_A, seed=3, passes=3,
                       rates={'force': 10.0, 'wheel': 10.0, 'ground': 5.0})
        write_bag(run.plowing_run(), src, {'field': 'north', 'tractor': 'u650'})
    d = cfg.tmp / f'small_{n}'
    if not d.exists():
        for i in range(n):
            shutil.copytree(src, d / f'run{i:05d}', copy_function=os.link)
    return d


def bench_season_scaling(cfg):
    from tire_traction.season.engine import default_jobs
    sizes = (10, 30, 100) if cfg.quick else (10, 100, 1000)
    jobs = default_jobs()
    per, walls = {}, {}
    cli = [sys.executable, '-m', 'tire_traction.cli', 'season']
    for n in sizes:
        d = _small_bags(cfg, n)
        out = cfg.tmp / f'small_out_{n}'
        walls[n] = _wall(cli + [str(d), '--jobs', str(jobs), '--out', str(out)])
        per[n] = walls[n] / n
        print(f'    {n} bags: {walls[n]:.1f} s, {per[n]:.3f} s per bag', flush=True)
        bags_bytes = sum(f.stat().st_size for f in (d / 'run00000').iterdir())
    r = per[sizes[-1]] / per[sizes[1]]
    return [dict(name='season_scaling', what=f'season: cost per bag with {sizes[-1]} small bags '
                 f'({bags_bytes / 1e3:.0f} kB, 3 passes each; --jobs {jobs}; whole process: '
                 'start-up, scoring, calibration, summaries, report)', value=per[sizes[-1]],
                 unit='s', baseline=per[sizes[1]],
                 baseline_what=f'cost per bag with {sizes[1]} bags', ratio=r,
                 target='<= 1.2 (linear)', passed=r <= 1.2,
                 extra={f'per_bag_{n}_s': per[n] for n in sizes},
                 samples=dict(wall_s=walls, per_bag_s=per))]


BENCHES = {'season_jobs': bench_season_jobs, 'season_dask': bench_season_dask,
           'season_per_bag': bench_season_per_bag, 'season_scaling': bench_season_scaling}
