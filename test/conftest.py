"""Shared fixtures: isolated DDS per test, one rclpy Context per test, bounded spins.

Each test that touches ROS gets its own ROS_DOMAIN_ID (:mod:`helpers.dds`: the next id of
this pytest-xdist worker's share, so concurrent workers never meet) and localhost-only
discovery, set before ``rclpy.init(context=...)`` (subprocesses inherit them through
``os.environ``).  Tests that start ROS processes without the fixture run in their worker's
current domain (set for the whole worker at start-up).  Every process of the run has the Fast
DDS profile of helpers/fastdds_tests.xml (announcements every 0.25 s, writer heartbeats every
50 ms; a caller's ``FASTRTPS_DEFAULT_PROFILES_FILE`` wins).  rclpy is imported only by those
fixtures: without rclpy the ROS-free tests still run and the ROS ones are skipped.
"""
import os

import pytest

from helpers import dds, xdist_groups

_OFFSET = dds.run_offset()
# the worker's own domain (held for the whole run) and localhost discovery for everything it
# starts; the ROS tests take one each from _DOMAINS
_WORKER_DOMAIN = dds.Domains(*dds.worker(), offset=_OFFSET)
os.environ['ROS_DOMAIN_ID'] = str(_WORKER_DOMAIN.next())
_DOMAINS = dds.Domains(*dds.worker(), offset=_OFFSET)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)
# Fast DDS: announcements every 0.25 s and writer heartbeats every 50 ms (discovery of a
# subprocess and the acknowledgement wait took up to 3 s each), for everything it starts
dds.fast_dds(os.environ)


def pytest_report_header(config):
    k, n = dds.worker()
    return (f'DDS: ROS_DOMAIN_ID {dds.FIRST}..{dds.LAST}, (id - {dds.FIRST}) % {n} == the '
            f'worker index, one free id per test from {_OFFSET}; discovery LOCALHOST')


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    # make test (--dist loadgroup): the costly modules on one worker each, the longest units
    # handed out first (helpers/xdist_groups.py); a run without it keeps the collected order
    if getattr(config.option, 'loadgroup', False):
        xdist_groups.order(items)
        xdist_groups.apply_groups(items)


def pytest_sessionfinish(session, exitstatus):
    if exitstatus == pytest.ExitCode.NO_TESTS_COLLECTED:
        # say it in words: a run that tested nothing must not pass for a green one
        session.config.get_terminal_writer().line(
            'pytest: no tests ran (exit 5): the selection matched nothing', red=True)


@pytest.fixture
def ros_env(monkeypatch):
    """This test's own domain id + localhost discovery in os.environ (also for subprocesses)."""
    monkeypatch.setenv('ROS_DOMAIN_ID', str(_DOMAINS.next()))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    return dict(os.environ)


@pytest.fixture
def ros_context(ros_env):
    rclpy = pytest.importorskip('rclpy')
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        ctx.try_shutdown()


@pytest.fixture
def ros(ros_context):
    from helpers.ros import Ros
    r = Ros(ros_context)
    try:
        yield r
    finally:
        r.close()
