"""usv_common.ros.domain: runs on one machine claim ROS domains by lock, never share one."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from usv_common.ros import domain


@pytest.fixture
def locks(tmp_path, monkeypatch):
    """The claims' lock files in a folder of this test's own."""
    monkeypatch.setattr(domain, "lock_dir", lambda: tmp_path / "locks")
    return tmp_path / "locks"


def test_a_claimed_domain_is_not_claimed_again_until_released(locks):
    first = domain.try_claim(7, "first")
    assert first is not None and domain.holder(7) == (os.getpid(), "first")
    assert domain.try_claim(7, "second") is None  # another descriptor, same lock: held
    first.release()
    again = domain.try_claim(7, "second")
    assert again is not None
    again.release()


def test_claim_free_skips_held_domains_and_says_when_none_is_left(locks):
    held = [domain.try_claim(d) for d in (1, 2, 3)]
    free = domain.claim_free(range(1, 5))
    assert free.domain == 4
    with pytest.raises(RuntimeError, match="claimed by another run"):
        domain.claim_free(range(1, 5))
    for claim in [*held, free]:
        claim.release()


def test_a_killed_holder_leaves_its_domain_free(locks):
    # SIGKILL: the kernel drops the flock with the process; no stale lock blocks the next run.
    code = textwrap.dedent(f"""
        import os, sys, time
        from usv_common.ros import domain
        domain.lock_dir = lambda: __import__("pathlib").Path({str(locks)!r})
        claim = domain.try_claim(9, "child")
        print("held" if claim else "busy", flush=True)
        time.sleep(60)
    """)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "held"
        assert domain.try_claim(9) is None
        assert domain.holder(9)[0] == child.pid
    finally:
        child.kill()
        child.wait()
    claim = domain.try_claim(9)
    assert claim is not None
    claim.release()


def test_a_run_moves_off_a_busy_checkout_domain_but_stays_in_a_chosen_or_parents_one(locks):
    other = domain.try_claim(60, "mission.sh elsewhere")
    assert other is not None
    # Not held by an ancestor of this process: a checkout domain moves, a chosen one stays.
    env = {"ROS_DOMAIN_ID": "60", "USV_CHECKOUT_DOMAIN_ID": "60"}
    other._handle.seek(0)
    other._handle.truncate()
    other._handle.write(f"{2**22 + 7} elsewhere\n")  # a pid that is no ancestor of ours
    other._handle.flush()
    moved, note = domain.claim_for_run("mission.sh here", env)
    assert moved is not None and moved.domain in domain.TEST_DOMAINS
    assert env["ROS_DOMAIN_ID"] == str(moved.domain) and "uses domain" in note
    moved.release()
    chosen = {"ROS_DOMAIN_ID": "60"}
    kept, note = domain.claim_for_run("mission.sh here", chosen)
    assert kept is None and chosen["ROS_DOMAIN_ID"] == "60" and "hear each other" in note
    # Held by this process (as a test worker holds the domain of the mission.sh it starts).
    other._handle.seek(0)
    other._handle.truncate()
    other._handle.write(f"{os.getpid()} pytest gw0\n")
    other._handle.flush()
    child_env = {"ROS_DOMAIN_ID": "60", "USV_CHECKOUT_DOMAIN_ID": "60"}
    inside, note = domain.claim_for_run("mission.sh child", child_env)
    assert inside is None and note is None and child_env["ROS_DOMAIN_ID"] == "60"
    other.release()


def test_a_bad_domain_id_is_left_alone(locks):
    claim, note = domain.claim_for_run("x", {"ROS_DOMAIN_ID": "abc"})
    assert claim is None and "not a domain id" in note


def test_ancestry_is_read_from_proc():
    assert domain.is_ancestor(os.getpid())
    assert domain.is_ancestor(os.getppid())
    assert not domain.is_ancestor(2**22 + 7)


def test_this_test_process_runs_in_the_domain_conftest_gave_it():
    # tests/conftest.py: the caller's domain (plus the xdist worker's index) when the caller
    # chose one, else a domain of 1..50 that this pytest process holds the claim on.
    number = int(os.environ["ROS_DOMAIN_ID"])
    caller = os.environ.get("USV_TEST_CALLER_DOMAIN")
    if caller:
        worker = os.environ.get("PYTEST_XDIST_WORKER", "")
        assert number == int(caller) + (int(worker[2:]) if worker.startswith("gw") else 0)
        return
    assert number in domain.TEST_DOMAINS
    assert domain.try_claim(number) is None
    assert domain.holder(number)[0] == os.getpid()
