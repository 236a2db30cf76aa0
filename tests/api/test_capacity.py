"""Worker and connection counts that fit a container: the CPUs the process may use (cgroup
quota, affinity), and the warning when the pools exceed the server's connections."""

from __future__ import annotations

import os

import pytest

from app.api.capacity import Pool, cgroup_cpu_quota, connection_warning, usable_cpus


def _cgroup(tmp_path, cpu_max: str):
    (tmp_path / "cpu.max").write_text(cpu_max + "\n")
    return tmp_path


def test_a_quota_of_two_cpus_caps_the_count(tmp_path):
    cgroup = _cgroup(tmp_path, "200000 100000")
    assert cgroup_cpu_quota(cgroup) == 2.0
    assert usable_cpus(cgroup) == min(2, len(os.sched_getaffinity(0)))


def test_half_a_cpu_is_one_and_no_quota_is_the_affinity(tmp_path):
    assert usable_cpus(_cgroup(tmp_path, "50000 100000")) == 1
    assert cgroup_cpu_quota(_cgroup(tmp_path, "max 100000")) is None
    assert usable_cpus(tmp_path) == len(os.sched_getaffinity(0))


def test_cgroup_v1_quota_is_read(tmp_path):
    (tmp_path / "cpu").mkdir()
    (tmp_path / "cpu" / "cpu.cfs_quota_us").write_text("300000\n")
    (tmp_path / "cpu" / "cpu.cfs_period_us").write_text("100000\n")
    assert cgroup_cpu_quota(tmp_path) == 3.0


def test_the_affinity_counts_not_the_machine(monkeypatch, tmp_path):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    monkeypatch.setattr(os, "cpu_count", lambda: 16)
    assert usable_cpus(tmp_path) == 1


@pytest.mark.parametrize(("workers", "warned"), [(4, False), (10, False), (11, True)])
def test_pools_past_max_connections_are_warned_about(workers, warned):
    pool = Pool(size=5, max_overflow=5, timeout=10, connect_timeout=5)
    warning = connection_warning(workers, pool, max_connections=100)
    assert (warning is not None) == warned
    if warned:
        assert "110" in warning and "max_connections (100)" in warning
