"""Helpers shared by the EGM tests (imported by name: pytest puts this folder on sys.path)."""

from __future__ import annotations


def host_stalled(reason: str | None, result, faults) -> bool:  # type: ignore[no-untyped-def]
    """A lost-link stop that the fault plan did not cause, while the virtual YuMi's own process was
    held up for most of the link timeout: the shared machine, not the protocol under test."""
    return (bool(reason) and "no EgmRobot message" in reason and faults.cut_at is None
            and result.longest_cycle_s > 0.08)
