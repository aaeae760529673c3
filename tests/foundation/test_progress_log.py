"""The plain progress log: a process without logging set up (a ddp_spawn rank) still prints it."""

from __future__ import annotations

import logging

from latcoop.run.callbacks.progress import ensure_handler


def test_a_logger_with_nowhere_to_print_gets_one_stderr_handler(capsys):
    spawned = logging.Logger("latcoop-spawned")  # outside the hierarchy: no root handlers above it
    assert ensure_handler(spawned) and not ensure_handler(spawned)
    spawned.info("epoch %d validation", 1)
    assert capsys.readouterr().err.count("epoch 1 validation") == 1


def test_a_logger_that_already_prints_is_left_alone():
    configured = logging.Logger("latcoop-configured")
    configured.addHandler(logging.NullHandler())
    assert not ensure_handler(configured) and len(configured.handlers) == 1
