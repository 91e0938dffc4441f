"""ROS domains claimed per run on this machine, so that two runs never hear each other.

Every process of a simulated run talks on one DDS domain (``ROS_DOMAIN_ID``). Two runs in one
domain mix silently: each simulator's IMU, fixes and clock reach the other's nodes, whose
filters then reject "outliers" and restart on clocks that jump back. So a run *claims* its
domain with an advisory lock, ``<tmp>/usv-ros-domains/<id>.lock`` (``flock``: released by the
kernel when the holder exits, even by SIGKILL; the file holds the holder's pid and purpose).

- The test suite (tests/conftest.py) claims a free domain per pytest process from
  ``TEST_DOMAINS``.
- ``scripts/mission.sh`` claims the checkout's domain (scripts/env.sh); if another run holds
  it, the mission moves to a free domain of ``TEST_DOMAINS`` and says so. A run started by the
  holder itself (a test that starts mission.sh) runs inside its parent's claim.

Domain ids stay at or below 101, where Fast DDS's ports (7400 + 250 id + ...) are below Linux's
ephemeral range.
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import IO

#: Domains handed out by lock: test sessions, and missions moved off a busy checkout domain.
TEST_DOMAINS = range(1, 51)
#: Per-checkout domains of scripts/env.sh (51 + hash of the path % 51).
CHECKOUT_DOMAINS = range(51, 102)


def lock_dir() -> Path:
    """Where the claims' lock files live (one machine-wide directory)."""
    return Path(tempfile.gettempdir()) / "usv-ros-domains"


@dataclass
class DomainClaim:
    """A held claim on ``domain``; the lock goes with the process or with ``release``."""

    domain: int
    _handle: IO[str] | None

    def release(self) -> None:
        if self._handle is not None:
            self._handle.close()  # closing the descriptor drops the flock
            self._handle = None


def try_claim(domain: int, purpose: str = "") -> DomainClaim | None:
    """Claim ``domain`` now, or None if another process holds it. Never blocks."""
    folder = lock_dir()
    folder.mkdir(mode=0o777, exist_ok=True)
    handle = open(folder / f"{domain}.lock", "a+", encoding="utf-8")  # noqa: SIM115 (held)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        return None
    handle.seek(0)
    handle.truncate()
    handle.write(f"{os.getpid()} {purpose}\n")
    handle.flush()
    return DomainClaim(domain, handle)


def claim_free(
    candidates: Iterable[int] = TEST_DOMAINS, purpose: str = "", seed: int | None = None
) -> DomainClaim:
    """Claim the first free domain of ``candidates``, tried in an order shuffled by ``seed``
    (default: this pid, so that parallel callers rarely race for the same lock).

    Raises RuntimeError if every one is held.
    """
    order = list(candidates)
    random.Random(os.getpid() if seed is None else seed).shuffle(order)
    for domain in order:
        claim = try_claim(domain, purpose)
        if claim is not None:
            return claim
    raise RuntimeError(f"every ROS domain of {order[0]}..{order[-1]} is claimed by another run")


def holder(domain: int) -> tuple[int, str] | None:
    """(pid, purpose) written by the claim's holder, or None if unreadable."""
    try:
        text = (lock_dir() / f"{domain}.lock").read_text(encoding="utf-8").split(maxsplit=1)
        return int(text[0]), (text[1].strip() if len(text) > 1 else "")
    except (OSError, ValueError, IndexError):
        return None


def is_ancestor(pid: int, of: int | None = None) -> bool:
    """True if ``pid`` is ``of`` (default: this process) or one of its ancestors (Linux /proc)."""
    current = os.getpid() if of is None else of
    for _ in range(64):  # a process tree deeper than this is not ours to walk
        if current == pid:
            return True
        if current <= 1:
            return False
        try:
            status = Path(f"/proc/{current}/status").read_text(encoding="utf-8")
        except OSError:
            return False
        ppid = [line for line in status.splitlines() if line.startswith("PPid:")]
        current = int(ppid[0].split()[1]) if ppid else 0
    return False


def claim_for_run(purpose: str, env: dict | None = None) -> tuple[DomainClaim | None, str | None]:
    """Claim a run's domain (``env["ROS_DOMAIN_ID"]``, default os.environ) before any rclpy.

    - Free: claimed; the run stays in it.
    - Held by an ancestor (a test that started this run): the run stays, inside that claim.
    - Held by another run and it is the checkout's own (scripts/env.sh marks it with
      ``USV_CHECKOUT_DOMAIN_ID``): the run moves to a free domain, written back to ``env``.
    - Held by another run and chosen by the caller: the run stays (the caller asked for it).

    Returns the claim to hold for the run's life (or None) and a line for the log (or None).
    """
    env = os.environ if env is None else env
    text = env.get("ROS_DOMAIN_ID", "") or "0"
    if not text.isdigit():
        return None, f"ROS_DOMAIN_ID {text!r} is not a domain id: not claimed"
    domain = int(text)
    claim = try_claim(domain, purpose)
    if claim is not None:
        return claim, None
    held = holder(domain)
    if held is not None and is_ancestor(held[0]):
        return None, None
    who = f"pid {held[0]} ({held[1]})" if held else "another run"
    if env.get("USV_CHECKOUT_DOMAIN_ID") == text:
        claim = claim_free(TEST_DOMAINS, purpose)
        env["ROS_DOMAIN_ID"] = str(claim.domain)
        return claim, (
            f"ROS domain {domain} is in use by {who}: this run uses domain {claim.domain} "
            f"(watch it with ROS_DOMAIN_ID={claim.domain})"
        )
    return None, f"ROS domain {domain} (the caller's) is in use by {who}: both runs hear each other"
