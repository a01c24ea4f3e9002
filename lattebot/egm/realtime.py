"""Real-time scheduling for the 4 ms loops (``--realtime PRIORITY`` of ``lattebot egm`` and
``lattebot virtual-yumi``): on a machine that does other work, ordinary scheduling can hold a
process up for longer than EGM's 100 ms link timeout (docs/egm.md, "What was measured")."""

from __future__ import annotations

import os

from lattebot.errors import InputError


def use_fifo(priority: int | None) -> None:
    """Run this process with SCHED_FIFO at ``priority`` (1..99); None leaves the scheduling alone."""
    if priority is None:
        return
    if not 1 <= priority <= 99:
        raise InputError(f"real-time priority must be 1..99, got {priority}")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, AttributeError, OSError) as exc:
        raise InputError(f"cannot switch to real-time scheduling (SCHED_FIFO {priority}): "
                         f"{getattr(exc, 'strerror', None) or exc}; run as root, grant CAP_SYS_NICE, or drop "
                         "--realtime") from None
