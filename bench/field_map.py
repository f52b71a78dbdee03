"""``field_map`` (``bench/run_bench.py --only field_map``; or ``python bench/field_map.py
[--seeds N] [--repeats N]``): what ``tire-traction map`` costs and how well it recovers the
soil zones (docs/field.md §4).

Target row ``field_map``: ``tire-traction map bags/field_zones --params
config/field_zones.yaml`` (the 11-minute field run: every message through the estimation
core, the segmentation, the cells, the soil fits, the three files written) against
``tire-traction replay`` of the same bag with the same params file, both in this process
(warm: imports done once), interleaved repeat by repeat (who goes first alternates); the
ratio is the median of the per-repeat map / replay time.  Target <= 2.  Cells per second =
cells / the map's median time.

Target row ``field_map[zones]``: the field run rebuilt with ``--seeds`` seeds (the same
field, zones and drafts; new noise: ``synth.field.build_run(seed)``), each mapped; the share
of the determined cells whose 95 % interval holds their zone's true cohesion.  Target: at
least 0.90 (the identifier's intervals cover 92-96 % on synthetic runs,
docs/identification.md §6).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

BAG = ROOT / 'bags' / 'field_zones'
PARAMS = ROOT / 'config' / 'field_zones.yaml'


def time_rows(repeats: int, tmp: Path) -> dict:
    from tire_traction.cli import map as map_cli
    from tire_traction.cli import replay
    from tire_traction.cli.common import load_node_params
    from tire_traction.field import build_field_map

    def run_map():
        assert map_cli.main([str(BAG), '--params', str(PARAMS), '--out', str(tmp / 'map'),
                             '--force', '--quiet']) == 0

    def run_replay():
        assert replay.main([str(BAG), '--params', str(PARAMS), '--quiet']) == 0
    run_map()
    run_replay()
    cells = len(build_field_map([BAG], load_node_params(PARAMS)).cells)
    t_map, t_rep = [], []
    for rep in range(repeats):
        steps = [(run_replay, t_rep), (run_map, t_map)]
        if rep % 2:
            steps.reverse()
        for fn, acc in steps:
            t0 = time.perf_counter()
            fn()
            acc.append(time.perf_counter() - t0)
        print(f'    repeat {rep + 1}: map {t_map[-1]:.2f} s, replay {t_rep[-1]:.2f} s', flush=True)
    ratios = [m / r for m, r in zip(t_map, t_rep)]
    tm = statistics.median(t_map)
    return dict(name='field_map', value=tm, unit='s', baseline=statistics.median(t_rep),
                ratio=statistics.median(ratios), cells=cells, cells_per_s=cells / tm,
                ratios=ratios, map_s=t_map, replay_s=t_rep, target='ratio <= 2',
                passed=statistics.median(ratios) <= 2.0)


def cli_rows(repeats: int, tmp: Path) -> dict:
    """The same comparison as two fresh processes (``python -m tire_traction.cli.main map
    ...`` / ``replay ...``: imports included), interleaved; wall time."""
    import os
    import subprocess
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    base = [sys.executable, '-m', 'tire_traction.cli.main']
    cmds = {'map': base + ['map', str(BAG), '--params', str(PARAMS), '--out',
                           str(tmp / 'map_cli'), '--force', '--quiet'],
            'replay': base + ['replay', str(BAG), '--params', str(PARAMS), '--quiet']}
    t = {'map': [], 'replay': []}
    for rep in range(repeats):
        order = ['replay', 'map'] if rep % 2 == 0 else ['map', 'replay']
        for k in order:
            t0 = time.perf_counter()
            subprocess.run(cmds[k], env=env, check=True, stdout=subprocess.DEVNULL)
            t[k].append(time.perf_counter() - t0)
    ratios = [m / r for m, r in zip(t['map'], t['replay'])]
    return dict(map_s=t['map'], replay_s=t['replay'], ratios=ratios,
                ratio=statistics.median(ratios), value=statistics.median(t['map']),
                baseline=statistics.median(t['replay']))


def zone_rows(seeds: int, tmp: Path) -> dict:
    from tire_traction.cli.common import load_node_params
    from tire_traction.field import build_field_map
    from tire_traction.synth import field as synth
    params = load_node_params(PARAMS)
    hit = det = cells = 0
    per_zone = {}
    for k in range(seeds):
        seed = 1000 + k
        bag = tmp / f'field_{seed}'
        synth.write_bag(synth.build_run(seed), bag)
        fm = build_field_map([bag], params)
        n_hit = 0
        for c in fm.cells:
            cells += 1
            if not c.determined:
                continue
            det += 1
            truth = synth.zone_truth(c.easting_m + c.cell_m / 2)['soil.cohesion_kpa']
            lo, hi = c.soil['soil.cohesion_kpa'].ci95
            ok = lo <= truth <= hi
            hit += ok
            n_hit += ok
            z = per_zone.setdefault(truth, [0, 0])
            z[0] += ok
            z[1] += 1
        print(f'    seed {seed}: {fm.determined_cells} of {len(fm.cells)} cells determined, '
              f'{n_hit} hold the truth', flush=True)
        for p in bag.iterdir():
            p.unlink()
        bag.rmdir()
    cov = hit / det if det else float('nan')
    return dict(name='field_map[zones]', value=cov, unit='coverage', seeds=seeds, cells=cells,
                determined=det, covered=hit,
                per_zone={f'c={t:g} kPa': f'{a}/{b}' for t, (a, b) in per_zone.items()},
                target='>= 0.90', passed=cov >= 0.90)


def run(cfg) -> list:
    """run_bench.py's entry: the two rows (cfg.repeats, cfg.quick: 4 seeds, else 20)."""
    tmp = Path(cfg.tmp) / 'field_map'
    tmp.mkdir(parents=True, exist_ok=True)
    t = time_rows(cfg.repeats, tmp)
    c = cli_rows(cfg.repeats, tmp)
    z = zone_rows(4 if cfg.quick else 20, tmp)
    rows = [dict(name=t['name'], what='tire-traction map of bags/field_zones (the core over the '
                 f'bag, segmentation, {t["cells"]} cells, soil fits, 3 files): s; '
                 f'{t["cells_per_s"]:.1f} cells/s; per-repeat ratios '
                 f'{min(t["ratios"]):.2f}-{max(t["ratios"]):.2f}',
                 value=t['value'], unit='s', baseline=t['baseline'],
                 baseline_what='tire-traction replay of the same bag and params, interleaved',
                 ratio=t['ratio'], target='<= 2.0x replay', passed=t['passed'],
                 extra=dict(cells=t['cells'], cells_per_s=t['cells_per_s']),
                 samples=dict(map_s=t['map_s'], replay_s=t['replay_s'], ratios=t['ratios'])),
            dict(name='field_map[cli, info]', what='the same as two fresh processes '
                 '(tire-traction map / replay, imports included), wall s; per-repeat ratios '
                 f'{min(c["ratios"]):.2f}-{max(c["ratios"]):.2f}', value=c['value'], unit='s',
                 baseline=c['baseline'], baseline_what='tire-traction replay, fresh process',
                 ratio=c['ratio'], target='(info)', passed=True, info_only=True,
                 samples=dict(map_s=c['map_s'], replay_s=c['replay_s'])),
            dict(name=z['name'], what=f'{z["seeds"]} seeds of the field run: determined cells '
                 f'whose 95 % interval holds the zone truth ({z["covered"]}/{z["determined"]}; '
                 f'{z["per_zone"]})', value=z['value'], unit='', baseline=None,
                 baseline_what='', ratio=None, target='>= 0.90', passed=z['passed'],
                 extra=dict(per_zone=z['per_zone'], cells=z['cells'],
                            determined=z['determined']))]
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seeds', type=int, default=20)
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--skip-time', action='store_true')
    ap.add_argument('--skip-zones', action='store_true')
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if not a.skip_time:
            t = time_rows(a.repeats, tmp)
            print(f'field_map: map {t["value"]:.2f} s, replay {t["baseline"]:.2f} s, ratio '
                  f'{t["ratio"]:.2f} (per repeat {min(t["ratios"]):.2f}-{max(t["ratios"]):.2f}),'
                  f' {t["cells"]} cells, {t["cells_per_s"]:.1f} cells/s: '
                  f'{"PASS" if t["passed"] else "MISS"} (<= 2)')
            c = cli_rows(a.repeats, tmp)
            print(f'field_map[cli]: map {c["value"]:.2f} s, replay {c["baseline"]:.2f} s, '
                  f'ratio {c["ratio"]:.2f} (per repeat {min(c["ratios"]):.2f}-'
                  f'{max(c["ratios"]):.2f}) (info)')
        if not a.skip_zones:
            z = zone_rows(a.seeds, tmp)
            print(f'field_map[zones]: {z["covered"]}/{z["determined"]} determined cells hold '
                  f'the truth ({z["value"]:.3f}; {z["per_zone"]}; {z["cells"]} cells in all): '
                  f'{"PASS" if z["passed"] else "MISS"} (>= 0.90)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
