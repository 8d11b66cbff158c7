"""Shared fixtures. Every DDS test runs on a ROS domain id owned by this test process alone."""
from __future__ import annotations

import fcntl
import os
import tempfile

import pytest

_LOCK_DIR = os.path.join(tempfile.gettempdir(), "rotor_dynamics_ros_domains")
_held = []


def _claim_domain_id() -> int:
    """Claim a free ROS domain id in 1..101 with an exclusive file lock held for the process lifetime.

    Other processes on this machine may use ROS on the same topic names; a lock per id keeps two
    concurrent test runs (ours or another checkout's) off the same domain.
    """
    os.makedirs(_LOCK_DIR, exist_ok=True)
    start = os.getpid() % 101
    for k in range(101):
        domain = 1 + (start + k) % 101
        fd = os.open(os.path.join(_LOCK_DIR, f"{domain}.lock"), os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        _held.append(fd)
        return domain
    raise RuntimeError("no free ROS domain id in 1..101")


_DOMAIN_ID = None


def domain_id() -> int:
    """This process's ROS domain id (claimed once)."""
    global _DOMAIN_ID
    if _DOMAIN_ID is None:
        _DOMAIN_ID = _claim_domain_id()
        # Child processes started by tests (the node executable, replay) inherit it.
        os.environ["ROS_DOMAIN_ID"] = str(_DOMAIN_ID)
    return _DOMAIN_ID


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    return domain_id()


@pytest.fixture
def ros_context(ros_domain_id):
    """A private, initialized rclpy Context on this process's domain; shut down afterwards."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        yield ctx
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)
