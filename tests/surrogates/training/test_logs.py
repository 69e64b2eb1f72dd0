"""The rank-aware logger: once per run from rank zero, or every rank with its number."""

import logging

import pytest
from lightning.pytorch.utilities.rank_zero import rank_zero_only

from surrogates.training.logs import RankedLogger


@pytest.fixture
def rank(monkeypatch):
    def set_rank(r):
        monkeypatch.setattr(rank_zero_only, "rank", r, raising=False)

    return set_rank


def test_rank_zero_logger_writes_on_rank_zero_only(rank, caplog):
    log = RankedLogger("wakeplan.test")
    with caplog.at_level(logging.INFO, logger="wakeplan.test"):
        rank(1)
        log.info("from rank one")
        rank(0)
        log.info("from rank zero %d", 7)
    assert [r.getMessage() for r in caplog.records] == ["from rank zero 7"]


def test_every_rank_logger_names_the_rank(rank, caplog):
    log = RankedLogger("wakeplan.test", rank_zero_only=False)
    with caplog.at_level(logging.WARNING, logger="wakeplan.test"):
        rank(3)
        log.warning("done %s", "x")
        log.info("below the level")
    assert [r.getMessage() for r in caplog.records] == ["[rank 3] done x"]
