"""Shared fixtures: isolated DDS per test, one rclpy Context per test, bounded spins.

Each test that touches ROS gets a random ROS_DOMAIN_ID and localhost-only discovery, set
before ``rclpy.init(context=...)`` (subprocesses inherit them through ``os.environ``).
rclpy is imported only by those fixtures: without rclpy the ROS-free tests still run and
the ROS ones are skipped.
"""
import os
import random

import pytest


@pytest.fixture
def ros_env(monkeypatch):
    """Random domain id + localhost discovery in os.environ (also for subprocesses)."""
    monkeypatch.setenv('ROS_DOMAIN_ID', str(random.randint(1, 101)))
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
