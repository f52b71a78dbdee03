"""How ``make test`` (``pytest -n auto --dist loadgroup``) shares the suite between its
pytest-xdist workers (docs/testing.md, "The suite in parallel").

* **Groups.** A module whose module-scoped fixtures (or per-process caches) are costly runs
  on one worker, so they are computed once: ``--dist load`` hands tests out one by one, so
  both workers computed them, and a worker computed them again whenever the module's tests
  came to it between other modules' (pytest tears a module fixture down when the next test
  is another module's).  :data:`SHARED_SETUP` names those modules; a module can also say so
  itself with ``pytestmark = pytest.mark.xdist_group(NAME)``.
* **Longest first.** The grouped modules and the slowest single tests are handed out first
  (:data:`LONG_FIRST`; longest-processing-time-first scheduling), so that no long unit
  starts when the other worker is about to run out of work.
* **pytest 9.2 and pytest-xdist 3.8**: xdist tells its scheduler a test's group by adding
  ``@GROUP`` to the test's ``_nodeid``, which pytest 9.2 no longer reads (its node id is a
  structured ``_id``): every group was silently split (pytest-xdist issue 1386).
  :func:`apply_groups` sets the suffix on the id pytest uses, and refuses to go on
  (``pytest.UsageError``) if the suffix does not show in ``item.nodeid``.
"""
import pytest

#: module -> why its tests share one worker (the costly setup they share); a module named
#: in :data:`SPLIT` is cut into that many groups of consecutive tests instead (its setup is
#: then computed once per group: a long module still parallelises)
SHARED_SETUP = {
    'test/test_json_contracts.py': 'module fixtures: every JSON-writing command run once',
    'test/test_ros_layout.py': 'module fixture: colcon build of the package',
    'test/season/test_season.py': 'module fixtures: the synthetic season made and scored',
    'test/field/test_map.py': 'module fixture: the field map of the bundled bag',
    'test/bagio/test_variants.py': 'module fixture: the bag variants written',
    'test/estimator/test_identify_core.py': 'lru caches: the bundled run through the core '
                                            'and calibrate --online',
    'test/model/test_baselines.py': 'module fixtures: the baseline models replayed',
    'test/cli/test_replay.py': 'module fixture: the bundled bag replayed',
}
SPLIT = {'test/bagio/test_variants.py': 2}

#: handed out first, in this order (module or node id prefix): the longest units
LONG_FIRST = (
    'test/season/test_season.py',
    'test/bagio/test_variants.py',
    'test/test_json_contracts.py',
    'test/test_ros_layout.py',
    'test/test_packaging.py::test_non_editable_install_finds_its_bag_from_another_directory',
    'test/estimator/test_identify_node.py::test_the_node_over_dds_ends_with_the_estimate',
    'test/estimator/test_identify_core.py',
    'test/estimator/test_stopping.py::test_stop_at_random_moments',
    'test/synth/test_plowing.py::test_rerun_gives_same_messages',
    'test/synth/test_field.py::test_rerun_gives_the_committed_messages',
    'test/synth/test_mfwd.py::test_rerun_gives_the_committed_messages',
    'test/estimator/test_log_replay.py',
    'test/bagio/test_reader.py::test_streaming_memory_is_flat',
    'test/bagio/test_reader.py::test_log_time_merge_keeps_memory_flat',
    'test/analysis/test_identification.py',
    'test/field/test_map.py',
    'test/cli/test_replay.py',
    'test/model/test_baselines.py',
    'test/test_docs.py',
)


def _module(nodeid: str) -> str:
    return nodeid.split('::', 1)[0]


def group_names(item) -> list:
    """The xdist groups of ``item``: its ``xdist_group`` marks (as pytest-xdist reads them)."""
    names = {str(m.args[0] if m.args else m.kwargs.get('name', 'default'))
             for m in item.iter_markers('xdist_group')}
    return sorted(names)


def rank(nodeid: str) -> int:
    """The position of ``nodeid`` in :data:`LONG_FIRST` (``len(LONG_FIRST)``: not listed)."""
    for i, prefix in enumerate(LONG_FIRST):
        if nodeid == prefix or nodeid.startswith(prefix):
            return i
    return len(LONG_FIRST)


def order(items) -> None:
    """Sort ``items`` in place: :data:`LONG_FIRST` first, in its order; the rest as
    collected (a stable sort: a module's tests keep their order)."""
    items.sort(key=lambda it: rank(it.nodeid))


def apply_groups(items) -> None:
    """Mark the :data:`SHARED_SETUP` modules' tests with their group and make every group
    reach pytest-xdist's ``loadgroup`` scheduler (the ``@GROUP`` node id suffix)."""
    count, seen = {}, {}
    for item in items:
        count[_module(item.nodeid)] = count.get(_module(item.nodeid), 0) + 1
    for item in items:
        mod = _module(item.nodeid)
        if mod in SHARED_SETUP and not group_names(item):
            i = seen[mod] = seen.get(mod, -1) + 1
            parts = SPLIT.get(mod, 1)
            name = mod if parts == 1 else f'{mod}#{i * parts // count[mod] + 1}'
            item.add_marker(pytest.mark.xdist_group(name))
        names = group_names(item)
        if not names:
            continue
        suffix = '@' + '_'.join(names)
        if item.nodeid.endswith(suffix):
            continue                        # the scheduler sees it already
        if hasattr(item, '_id'):            # pytest >= 9.2: the structured node id
            from _pytest.nodeid import NodeId
            item._id = NodeId.parse(item.nodeid + suffix)
        else:
            item._nodeid = item.nodeid + suffix
        if not item.nodeid.endswith(suffix):
            raise pytest.UsageError(
                f'--dist loadgroup: cannot give {item.nodeid} its group {suffix[1:]} '
                '(test/helpers/xdist_groups.py): the groups would be split silently')
