"""Loggers that know the process's rank: under DDP every rank runs the same code, and a message
said once per run should appear once, not once per GPU."""

from __future__ import annotations

import logging


def current_rank() -> int:
    """The global rank Lightning set for this process (0 outside distributed runs)."""
    from lightning.pytorch.utilities.rank_zero import rank_zero_only

    return int(getattr(rank_zero_only, "rank", 0) or 0)


class RankedLogger(logging.LoggerAdapter):
    """``logging.getLogger(name)`` that writes on global rank zero only; with
    ``rank_zero_only=False`` every rank writes and each line starts with ``[rank k]``."""

    def __init__(self, name: str, rank_zero_only: bool = True):
        super().__init__(logging.getLogger(name), {})
        self.rank_zero_only = rank_zero_only

    def log(self, level: int, msg, *args, **kwargs) -> None:
        if not self.isEnabledFor(level):
            return
        rank = current_rank()
        if self.rank_zero_only:
            if rank == 0:
                self.logger.log(level, msg, *args, **kwargs)
        else:
            self.logger.log(level, f"[rank {rank}] {msg}", *args, **kwargs)
