"""Reporting: tables, plots and pictures drawn from finished runs.

It owns the report over run folders (``report``: report.md, report.csv, the AP-against-latency
plots), learning curves (``learning_curve``) and the BEV pictures (``pictures``). It may import
``model`` (the prediction records) and the layers below it; never ``run``, ``bench`` or ``cli``.
"""
