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

import sys
from pathlib import Path

from .common import ArgumentParser, Number, Outputs, add_number, command, error

__all__ = ['main', 'KINDS']

PROG = 'tire-traction make-bag'

#: --kind -> (default seed, what it builds)
KINDS = {'plowing': (650, "the paper's table 2 plowing test (bags/plowing_u650)"),
         'mfwd': (4497, 'a synthetic MFWD tractor, four wheel joints (bags/mfwd_tractor)'),
         'season': (24, 'a synthetic season: a directory of small runs of two tractors on '
                        'two fields (docs/season.md)'),
         'field': (2323, 'a synthetic field with two soil zones and GNSS (bags/field_zones)')}


#: --seed: numpy's default_rng takes any non-negative integer; kept to 32 bits
SEED = Number(int, 0, 2**32 - 1)
#: --rate: the plowing bag's drawbar force rate [Hz] (>= the 20 Hz ground speed; the bag
#: of ~680 s holds 680 k force messages at the upper bound)
RATE = Number(float, 20.0, 1000.0, unit='Hz')
#: --days: days of the synthetic season (4 bags a day)
DAYS = Number(int, 1, 365)


@command(PROG)
def main(argv=None) -> int:
    ap = ArgumentParser(
        prog=PROG,
        description='Build a bundled bag: the plowing bag reconstructing the paper\'s table 2 '
                    'field test (default), or the synthetic MFWD tractor run (--kind mfwd).')
    ap.add_argument('out', help='output rosbag2 directory (e.g. bags/plowing_u650, '
                    'bags/mfwd_tractor)')
    ap.add_argument('--kind', choices=list(KINDS), default='plowing',
                    help='which bag: ' + '; '.join(f'{k} = {v[1]}' for k, v in KINDS.items()))
    add_number(ap, '--seed', type=SEED, default=None,
               help='random seed (default 650 for plowing, 4497 for mfwd, 2323 for field)')
    add_number(ap, '--rate', type=RATE, default=None,
               help='plowing only: drawbar force rate [Hz] (default 50; wheel 50 Hz, '
                    'ground speed 20 Hz)')
    add_number(ap, '--days', type=DAYS, default=None,
               help='season only: days of runs (default 2: 8 bags)')
    ap.add_argument('--force', action='store_true', help='replace OUT if it exists')
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    out = Path(args.out)
    if args.kind != 'plowing' and args.rate is not None:
        return error(PROG, '--rate is for --kind plowing only')
    if args.kind != 'season' and args.days is not None:
        return error(PROG, '--days is for --kind season only')
    outs = Outputs(args.force)
    outs.directory('OUT', out)
    outs.check()
    with outs:
        seed = KINDS[args.kind][0] if args.seed is None else args.seed
        outs.reserve()
        tmp = Path(outs.path('OUT'))
        what = ''
        with outs.writing('OUT'):
            if args.kind == 'season':
                from ..synth.season import write_season
                what = f'{len(write_season(tmp, days=args.days or 2, seed=seed))} bags, '
            elif args.kind == 'field':
                from ..synth.field import build_run, write_bag
                write_bag(build_run(seed), tmp)
            else:
                if args.kind == 'mfwd':
                    from ..synth.mfwd import build_run, write_bag
                    run = build_run(seed)
                else:
                    from ..synth.plowing import build_run, write_bag
                    run = build_run(seed, args.rate)
                write_bag(run, tmp)
                what = f"{sum(run[s]['t'].size for s in ('wheel', 'ground', 'force'))} messages, "
        size = sum(f.stat().st_size for f in tmp.rglob('*') if f.is_file())
        outs.commit()
    print(f'{PROG}: wrote {out} ({what}{size / 1e6:.2f} MB)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
