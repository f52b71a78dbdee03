"""``make mutation``: mutation testing with cosmic-ray over the modules of mutation/*.toml.

    python mutation/run.py [--label NAME] [--jobs N] [MODULE ...]

MODULE is the stem of a config in this folder (``MODULES`` below; default: all).  Each
module is mutated in its own copy of the repository (under the system temp folder: cosmic-ray
writes each mutant into the source file, so the work tree is never touched), ``--jobs``
modules at a time.  For each module:

1. ``cosmic-ray init`` lists every mutation of the module;
2. the mutations outside ``[cosmic-ray.filters.definitions] include`` (function names, the
   innermost ``def`` around the mutation) and those of operators outside ``OPERATORS`` below
   are marked skipped;
3. ``cosmic-ray baseline`` runs the test command on the unmutated copy (it must pass);
4. ``cosmic-ray exec`` runs the test command once per mutant.

Results: build/mutation/NAME/MODULE.json (counts, every survivor with its diff) and
build/mutation/NAME/summary.md.  A test file of the test command that does not exist in the
copy is left out and said so in the report (so that an older tree can be scored too).

docs/testing.md says how the survivors are judged.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import shlex
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
MODULES = ('slip', 'metrics', 'segmentation', 'core', 'core_wheel', 'core_modes', 'reader',
           'player',
           'vehicle', 'vehicle_params', 'identification', 'advice', 'soil', 'writer',
           'cdr', 'decode', 'types', 'spec')

# The operators used: arithmetic among + - * / (and & | on numpy masks), comparisons to
# their boundary (< <=, > >=) and to their negation, deleting a unary - / not / ~, adding a
# not, True/False, and/or, break/continue, numbers +-1, exception types, loops that never
# run, decorators removed.  Left out: ** // % << >> ^ as replacements and the comparisons to
# is / is not / the other direction, which multiply the count (three to ten mutants per
# site) and are nearly always killed by the first exception or caught by a sibling mutant.
_ARITH = ('Add', 'Sub', 'Mul', 'Div')
_CMP = {('Lt', 'LtE'), ('LtE', 'Lt'), ('Gt', 'GtE'), ('GtE', 'Gt'),        # boundary
        ('Lt', 'GtE'), ('LtE', 'Gt'), ('Gt', 'LtE'), ('GtE', 'Lt'),        # negation
        ('Eq', 'NotEq'), ('NotEq', 'Eq'), ('Is', 'IsNot'), ('IsNot', 'Is')}
OPERATORS = (
    {f'core/ReplaceBinaryOperator_{a}_{b}' for a in _ARITH for b in _ARITH if a != b}
    | {'core/ReplaceBinaryOperator_BitAnd_BitOr', 'core/ReplaceBinaryOperator_BitOr_BitAnd'}
    | {f'core/ReplaceComparisonOperator_{a}_{b}' for a, b in _CMP}
    | {'core/ReplaceUnaryOperator_Delete_USub', 'core/ReplaceUnaryOperator_Delete_Not',
       'core/ReplaceUnaryOperator_Delete_Invert'}
    | {f'core/{n}' for n in ('AddNot', 'ReplaceTrueWithFalse', 'ReplaceFalseWithTrue',
                             'ReplaceAndWithOr', 'ReplaceOrWithAnd', 'ReplaceBreakWithContinue',
                             'ReplaceContinueWithBreak', 'ExceptionReplacer', 'NumberReplacer',
                             'ZeroIterationForLoop', 'RemoveDecorator')})

_IGNORE = shutil.ignore_patterns('.git', '.venv', 'build', 'install', 'log', '__pycache__',
                                 '.hypothesis', '.pytest_cache', '*.egg-info', 'mutants')
_print_lock = threading.Lock()


def say(*a):
    with _print_lock:
        print(*a, flush=True)


def _load(module):
    import toml
    return toml.loads((HERE / f'{module}.toml').read_text())['cosmic-ray']


def _filter(session, cfg):
    """Mark the mutations outside the chosen definitions and operators as skipped."""
    from cosmic_ray.work_db import use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult
    include = set(cfg.get('filters', {}).get('definitions', {}).get('include', []))
    skip_def, skip_op, kept, seen_defs = [], [], 0, set()
    with use_db(str(session)) as db:
        for item in db.pending_work_items:
            m = item.mutations[0]
            seen_defs.add(m.definition_name)
            if m.operator_name not in OPERATORS:
                skip_op.append(item.job_id)
            elif include and m.definition_name not in include:
                skip_def.append(item.job_id)
            else:
                kept += 1
        for ids, why in ((skip_op, 'operator not used'), (skip_def, 'outside the definitions')):
            if ids:
                db.set_multiple_results(ids, WorkResult(output=f'skipped: {why}',
                                                        worker_outcome=WorkerOutcome.SKIPPED))
    return kept, len(skip_op), len(skip_def), sorted(include - seen_defs)


def _key(m, lines):
    """A mutant's identity across runs, robust to lines moving: operator, enclosing
    definition and the text of the mutated line."""
    text = lines[m.start_pos[0] - 1].strip() if 0 < m.start_pos[0] <= len(lines) else ''
    return [m.operator_name, m.definition_name or '', text]


_CARRIED = 'carried over: killed in '
_UNSAMPLED = 'skipped: not in the sample'


def _in_sample(items, lines, fraction):
    """The job ids of a deterministic sample of about ``fraction`` of the mutants: chosen by
    a hash of each mutant's key (and its rank among equal keys), so two runs of the same
    code sample the same mutants whatever their job ids."""
    import hashlib
    rank, keep = {}, set()
    def order(it):
        m = it.mutations[0]
        return m.start_pos, m.operator_name, m.occurrence
    for item in sorted(items, key=order):
        k = tuple(_key(item.mutations[0], lines))
        rank[k] = rank.get(k, -1) + 1
        h = hashlib.sha1(repr((k, rank[k])).encode()).digest()
        if int.from_bytes(h[:4], 'big') / 2 ** 32 < fraction:
            keep.add(item.job_id)
    return keep


def _sample(session, lines, fraction):
    """Mark the pending mutants outside the sample as skipped; the number kept."""
    from cosmic_ray.work_db import use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult
    with use_db(str(session)) as db:
        items = list(db.pending_work_items)
        keep = _in_sample(items, lines, fraction)
        out = [it.job_id for it in items if it.job_id not in keep]
        if out:
            db.set_multiple_results(out, WorkResult(output=_UNSAMPLED,
                                                    worker_outcome=WorkerOutcome.SKIPPED))
    return len(keep)


def _carry(session, lines, prior):
    """Mark as killed-before (skipped, carried) the mutants that the prior run killed; keep
    pending its survivors and the mutants it did not have.  Returns the number carried."""
    from collections import Counter

    from cosmic_ray.work_db import use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult
    before = Counter(tuple(k) for k in prior['mutant_keys'])
    alive = Counter(tuple(s['key']) for s in prior['survivors'])
    carried = []
    with use_db(str(session)) as db:
        for item in db.pending_work_items:
            k = tuple(_key(item.mutations[0], lines))
            if before[k] <= 0:
                continue                      # a mutant the prior run did not have: run it
            before[k] -= 1
            if alive[k] > 0:
                alive[k] -= 1                 # survived then: run it again
                continue
            carried.append(item.job_id)
        if carried:
            db.set_multiple_results(carried, WorkResult(
                output=_CARRIED + prior['label'], worker_outcome=WorkerOutcome.SKIPPED))
    return len(carried)


def _summary(session, lines):
    from cosmic_ray.work_db import use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome
    counts = {'killed': 0, 'survived': 0, 'timeout': 0, 'incompetent': 0, 'error': 0}
    survivors, keys = [], []
    with use_db(str(session)) as db:
        for item, res in db.completed_work_items:
            m = item.mutations[0]
            if res.worker_outcome == WorkerOutcome.SKIPPED:
                if (res.output or '').startswith(_CARRIED):
                    counts['killed'] += 1
                    counts['carried'] = counts.get('carried', 0) + 1
                    keys.append(_key(m, lines))
                continue
            keys.append(_key(m, lines))
            if res.worker_outcome != WorkerOutcome.NORMAL:
                counts['error'] += 1
            elif res.test_outcome == TestOutcome.SURVIVED:
                counts['survived'] += 1
                survivors.append({'job_id': item.job_id, 'operator': m.operator_name,
                                  'occurrence': m.occurrence, 'definition': m.definition_name,
                                  'line': m.start_pos[0], 'key': _key(m, lines),
                                  'diff': res.diff})
            elif res.test_outcome == TestOutcome.INCOMPETENT:
                counts['incompetent'] += 1
            elif (res.output or '').strip() == 'timeout':
                counts['timeout'] += 1
            else:
                counts['killed'] += 1
        pending = sum(1 for _ in db.pending_work_items)
    survivors.sort(key=lambda s: (s['line'], s['operator'], s['occurrence']))
    return counts, survivors, pending, sorted(keys)


def make_copy(module):
    """A copy of the repository (no .git, .venv, build output) for one module's mutants."""
    work = Path(tempfile.mkdtemp(prefix=f'tire-traction-mutation-{module}-'))
    shutil.copytree(REPO, work / 'repo', ignore=_IGNORE)
    return work


def run_module(module, work, out_dir, keep=False, omit=(), rerun_of=None, sample=None):
    cfg = _load(module)
    t0 = time.monotonic()
    copy = work / 'repo'
    env = dict(os.environ)
    env['PATH'] = str(Path(sys.executable).parent) + os.pathsep + env.get('PATH', '')
    env['PYTHONDONTWRITEBYTECODE'] = '1'
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('ROS_DOMAIN_ID', str(random.randint(1, 101)))
    report = {'module': module, 'module_path': cfg['module-path'], 'notes': [],
              'label': out_dir.name}
    lines = (copy / cfg['module-path']).read_text().splitlines()
    # leave out test files this tree does not have (an older tree scored with today's configs)
    words = shlex.split(cfg['test-command'])
    kept = []
    for w in words:
        path = w.split('::')[0]
        if path.startswith('test/') and not (copy / path).exists():
            report['notes'].append(f'{path} does not exist in this tree: left out')
            continue
        if path in omit:
            report['notes'].append(f'{path} left out (--omit)')
            continue
        kept.append(w)
    if not any(w.startswith('test/') for w in kept):
        report['notes'].append('no test file left: every mutant counts as survived')
        kept += ['--collect-only', 'test/__none__']   # fails fast: recorded below
    cfg_path = work / f'{module}.toml'
    import toml
    full = toml.loads((HERE / f'{module}.toml').read_text())
    full['cosmic-ray']['test-command'] = shlex.join(kept)
    cfg_path.write_text(toml.dumps(full))
    report['test_command'] = shlex.join(kept)
    session = work / f'{module}.sqlite'
    cr = str(Path(sys.executable).parent / 'cosmic-ray')

    def call(*args, check=True):
        p = subprocess.run([cr, *args], cwd=copy, env=env, capture_output=True, text=True)
        if check and p.returncode != 0:
            raise RuntimeError(f'cosmic-ray {args[0]} failed ({p.returncode}):\n'
                               f'{p.stdout[-3000:]}\n{p.stderr[-3000:]}')
        return p

    try:
        call('init', str(cfg_path), str(session))
        n_kept, n_op, n_def, missing = _filter(session, full['cosmic-ray'])
        report.update(mutants=n_kept, skipped_operator=n_op, skipped_definition=n_def)
        if missing:
            report['notes'].append(f'definitions not found in the module: {missing}')
        if sample is not None and sample < 1.0:
            n_kept = _sample(session, lines, sample)
            report['mutants'] = n_kept
            report['sample'] = sample
            report['notes'].append(f'a deterministic sample of {sample:.0%} of the mutants '
                                   f'({n_kept}): the score is an estimate')
        prior = None
        if rerun_of:
            p = REPO / 'build' / 'mutation' / rerun_of / f'{module}.json'
            prior = json.loads(p.read_text()) if p.exists() else None
            if not prior or 'mutant_keys' not in prior or prior.get('counts') is None:
                report['notes'].append(f'no usable {rerun_of} results: every mutant run')
                prior = None
        if prior is not None:
            n_carried = _carry(session, lines, prior)
            report['notes'].append(
                f'{n_carried} mutants killed in the {rerun_of} run (same operator, function '
                f'and line text) carried over as killed: the tests only grew since; its '
                f'survivors and every new mutant were run')
        say(f'[{module}] {n_kept} mutants ({n_op} of unused operators and {n_def} outside '
            f'the chosen functions skipped); baseline ...')
        b = call('baseline', str(cfg_path), check=False)
        report['baseline'] = 'pass' if b.returncode == 0 else 'FAIL'
        if b.returncode != 0:
            report['notes'].append('baseline fails on the unmutated code: no score '
                                   '(every mutant would count as killed); '
                                   + (b.stderr or b.stdout)[-1500:])
            say(f'[{module}] baseline FAILED: no score')
        else:
            say(f'[{module}] exec ...')
            call('exec', str(cfg_path), str(session))
            counts, survivors, pending, keys = _summary(session, lines)
            total = sum(v for k, v in counts.items() if k != 'carried')
            report.update(counts=counts, pending=pending, survivors=survivors, mutant_keys=keys,
                          score_percent=round(100.0 * (total - counts['survived']) / total, 1)
                          if total else None)
    finally:
        report['seconds'] = round(time.monotonic() - t0, 1)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / f'{module}.json').write_text(json.dumps(report, indent=2) + '\n')
        if not keep:
            shutil.rmtree(work, ignore_errors=True)
        else:
            report['notes'].append(f'copy kept in {work}')
    c = report.get('counts')
    say(f'[{module}] done in {report["seconds"]:.0f} s: '
        + (', '.join(f'{k} {v}' for k, v in c.items()) + f'; score {report["score_percent"]} %'
           if c else 'no score'))
    return report


def _markdown(reports, label):
    lines = [f'# Mutation testing: {label}', '',
             ('| module | mutants | killed (carried) | survived | timeout | incompetent | error '
              '| score % | time s |'), '|---|---|---|---|---|---|---|---|---|']
    for r in reports:
        c = r.get('counts') or {}
        killed = f"{c.get('killed', '')}" + (f" ({c['carried']})" if c.get('carried') else '')
        lines.append(f"| {r['module']} | {r.get('mutants', '')} | {killed} | "
                     f"{c.get('survived', '')} | {c.get('timeout', '')} | "
                     f"{c.get('incompetent', '')} | {c.get('error', '')} | "
                     f"{r.get('score_percent', 'no score')} | {r['seconds']:.0f} |")
    for r in reports:
        lines += ['', f"## {r['module']} ({r['module_path']})", '',
                  f"test command: `{r.get('test_command', '')}`"]
        lines += [f'- note: {n}' for n in r['notes']]
        for s in r.get('survivors', []):
            diff = '\n'.join(x for x in (s['diff'] or '').splitlines()
                             if x[:1] in '+-' and not x.startswith(('+++', '---')))
            lines += [(f"- line {s['line']} `{s['definition']}` {s['operator']} "
                       f"#{s['occurrence']}"), '', '```diff', diff, '```']
    return '\n'.join(lines) + '\n'


def report_session(module, work, label):
    """The report of a session run by hand in a kept copy ``work`` (``work/MODULE.sqlite``,
    ``work/repo``): e.g. an interrupted run resumed with ``cosmic-ray exec``."""
    cfg = _load(module)
    lines = (Path(work) / 'repo' / cfg['module-path']).read_text().splitlines()
    counts, survivors, pending, keys = _summary(Path(work) / f'{module}.sqlite', lines)
    total = sum(v for k, v in counts.items() if k != 'carried')
    return {'module': module, 'module_path': cfg['module-path'], 'label': label,
            'notes': [f'summarised from the session in {work}'], 'mutants': total + pending,
            'counts': counts, 'pending': pending, 'survivors': survivors, 'mutant_keys': keys,
            'score_percent': round(100.0 * (total - counts['survived']) / total, 1)
            if total else None, 'seconds': 0.0}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('modules', nargs='*', metavar='MODULE',
                    help=f'among {", ".join(MODULES)} (default: all)')
    ap.add_argument('--label', default='latest', help='results in build/mutation/LABEL')
    ap.add_argument('--jobs', type=int, default=2, help='modules mutated at once (default 2)')
    ap.add_argument('--keep', action='store_true', help='keep the repository copies')
    ap.add_argument('--from-session', metavar='DIR',
                    help='only write the report of one MODULE from a kept copy DIR (its '
                         'session run or resumed by hand)')
    ap.add_argument('--rerun-survivors-of', metavar='LABEL',
                    help="incremental: carry over as killed the mutants that LABEL's run "
                         'killed (matched by operator, function and line text), run only its '
                         'survivors and the new mutants (valid when the tests only grew)')
    ap.add_argument('--sample', type=float, metavar='FRACTION',
                    help='run a deterministic sample of this fraction of each module\'s '
                         'mutants (the same mutants in every run of the same code)')
    ap.add_argument('--omit', action='append', default=[], metavar='TEST_FILE',
                    help='leave this test file out of the test commands (to score the tests '
                         'as they were before it was added); repeatable')
    a = ap.parse_args(argv)
    out_dir = REPO / 'build' / 'mutation' / a.label
    mods = a.modules or list(MODULES)
    bad = [m for m in mods if m not in MODULES]
    if bad:
        ap.error(f'unknown module(s) {", ".join(bad)}: choose among {", ".join(MODULES)}')
    if a.from_session:
        if len(mods) != 1:
            ap.error('--from-session takes one MODULE')
        r = report_session(mods[0], a.from_session, a.label)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / f'{mods[0]}.json').write_text(json.dumps(r, indent=2) + '\n')
        say(_markdown([r], a.label).split('\n## ')[0])
        return 0
    # every copy first: the whole run scores the tree as it was when it started
    works = {m: make_copy(m) for m in mods}
    with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        reports = list(pool.map(lambda m: run_module(m, works[m], out_dir, a.keep,
                                                     tuple(a.omit), a.rerun_survivors_of,
                                                     a.sample),
                                mods))
    # the summary covers every module reported under this label (runs may be split)
    done = {r['module']: r for r in reports}
    for m in MODULES:
        p = out_dir / f'{m}.json'
        if m not in done and p.exists():
            done[m] = json.loads(p.read_text())
    md = _markdown([done[m] for m in MODULES if m in done], a.label)
    (out_dir / 'summary.md').write_text(md)
    say(md.split('\n## ')[0])
    say(f'details: {out_dir}/summary.md')
    return 0


if __name__ == '__main__':
    sys.exit(main())
