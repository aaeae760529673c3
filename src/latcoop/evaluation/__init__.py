"""Evaluation: the numbers a run reports.

It owns average precision and its bootstrap interval (``metrics``, ``bootstrap``), the
compensator's skill against the stale map (``skill``), the motion estimate's error
(``motion_error``, ``estimate_metrics``) and recovery of the latency loss (``recovery``). It may
import ``components``, ``data``, ``latency``, ``geometry`` and ``core``.
"""
