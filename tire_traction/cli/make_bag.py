"""``tire-traction make-bag OUT [--kind plowing|mfwd]``: rebuild a bundled bag,
deterministically (the synthesisers are :mod:`tire_traction.synth`; bags/README.md says what
is measured and what is synthesised).

* ``plowing`` (default): ``bags/plowing_u650``, the paper's table 2 plowing test
  (:mod:`tire_traction.synth.plowing`);
* ``mfwd``: ``bags/mfwd_tractor``, a SYNTHETIC MFWD tractor run with four wheel joints and
  wheel torques (:mod:`tire_traction.synth.mfwd`; its true parameters are
  ``config/mfwd_tractor.yaml``);
* ``season``: a directory of small SYNTHETIC runs of two tractors on two fields over
  ``--days`` days, for ``tire-traction season`` (:mod:`tire_traction.synth.season`,
  docs/season.md);
* ``field``: ``bags/field_zones``, a SYNTHETIC ploughing run over a field with two soil zones,
  GNSS position and velocity (:mod:`tire_traction.synth.field`; ``config/field_zones.yaml``).
"""

import argparse
import shutil
import sys
from pathlib import Path

__all__ = ['main', 'KINDS']

#: --kind -> (default seed, what it builds)
KINDS = {'plowing': (650, "the paper's table 2 plowing test (bags/plowing_u650)"),
         'mfwd': (4497, 'a synthetic MFWD tractor, four wheel joints (bags/mfwd_tractor)'),
         'season': (24, 'a synthetic season: a directory of small runs of two tractors on '
                        'two fields (docs/season.md)'),
         'field': (2323, 'a synthetic field with two soil zones and GNSS (bags/field_zones)')}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog='tire-traction make-bag',
        description='Build a bundled bag: the plowing bag reconstructing the paper\'s table 2 '
                    'field test (default), or the synthetic MFWD tractor run (--kind mfwd).')
    ap.add_argument('out', help='output rosbag2 directory (e.g. bags/plowing_u650, '
                    'bags/mfwd_tractor)')
    ap.add_argument('--kind', choices=list(KINDS), default='plowing',
                    help='which bag: ' + '; '.join(f'{k} = {v[1]}' for k, v in KINDS.items()))
    ap.add_argument('--seed', type=int, default=None,
                    help='random seed (default 650 for plowing, 4497 for mfwd, 2323 for '
                    'field)')
    ap.add_argument('--rate', type=float, default=None,
                    help='plowing only: drawbar force rate [Hz] (default 50; wheel 50 Hz, '
                    'ground speed 20 Hz)')
    ap.add_argument('--days', type=int, default=2,
                    help='season only: days of runs (default 2: 8 bags)')
    ap.add_argument('--force', action='store_true', help='replace OUT if it exists')
    args = ap.parse_args(argv)
    out = Path(args.out)
    if out.exists():
        if not args.force:
            print(f'make-bag: {out} exists (use --force to replace it)', file=sys.stderr)
            return 2
        shutil.rmtree(out) if out.is_dir() else out.unlink()
    seed = KINDS[args.kind][0] if args.seed is None else args.seed
    if args.kind == 'season':
        if args.rate is not None or args.days < 1:
            print('make-bag: --kind season takes --days >= 1 and no --rate', file=sys.stderr)
            return 2
        from ..synth.season import write_season
        bags = write_season(out, days=args.days, seed=seed)
        size = sum(f.stat().st_size for f in out.rglob('*') if f.is_file())
        print(f'make-bag: wrote {out} ({len(bags)} bags, {size / 1e6:.2f} MB)')
        return 0
    if args.kind != 'plowing' and args.rate is not None:
        print('make-bag: --rate is for --kind plowing only', file=sys.stderr)
        return 2
    if args.kind == 'field':
        from ..synth.field import build_run, write_bag
        write_bag(build_run(seed), out)
        size = sum(p.stat().st_size for p in out.iterdir())
        print(f'make-bag: wrote {out} ({size / 1e6:.2f} MB)')
        return 0
    if args.kind == 'mfwd':
        from ..synth.mfwd import build_run, write_bag
        run = build_run(seed)
    else:
        from ..synth.plowing import build_run, write_bag
        if args.rate is not None and args.rate < 20:
            print('make-bag: --rate must be >= 20 Hz', file=sys.stderr)
            return 2
        run = build_run(seed, args.rate)
    write_bag(run, out)
    n = sum(run[s]['t'].size for s in ('wheel', 'ground', 'force'))
    size = sum(p.stat().st_size for p in out.iterdir())
    print(f'make-bag: wrote {out} ({n} messages, {size / 1e6:.2f} MB)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
