"""How much of the latency's loss a compensator wins back, and how much of that is its own.

From the rows of ``latcoop.reporting.report.collect`` (one per evaluated run; a row's *family* is the first
folder of its run path, i.e. the sweep it belongs to):

- **recovery** of a row at latency tau: ``(AP - AP_ref(tau)) / (AP_ref(0) - AP_ref(tau))``, the
  share of the reference detector's loss (the frozen DiscoNet) that the row wins back;
- **own share** of a compensated row: the same against its *bypassed twin* (the same checkpoint
  tested with ``model.bypass_compensator=true``): ``(AP - AP_twin(tau)) / (AP_twin(0) - AP_twin(tau))``,
  what the compensator itself wins back of its own detector's loss. A row that also fine-tuned
  the detector has a recovery that mixes both; its own share does not.

Recoveries are left blank where the reference (or twin) loses less than ``MIN_LOSS`` AP points,
since a ratio of two small differences says nothing.
"""

from __future__ import annotations

import math
from typing import Any, Optional

MIN_LOSS = 1.0  # AP points (per cent)


def family(row: dict[str, Any]) -> str:
    """The sweep a row belongs to: the first folder of its run path."""
    return str(row["run"]).split("/", 1)[0]


def by_latency(rows: list[dict[str, Any]], name: str, key: str) -> dict[float, float]:
    """{latency: AP in per cent} of the family ``name`` (fixed-latency runs only; ``key`` may name
    an interval's end, ``ap@0.5_lo``; rows without it are left out)."""
    return {float(r["latency"]): 100 * float(r[key]) for r in rows
            if family(r) == name and r["channel"] == "fixed" and key in r}


def share(value: float, reference: dict[float, float], tau: float) -> Optional[float]:
    """The share of ``reference``'s loss at ``tau`` that ``value`` wins back (None: no loss to win back)."""
    if 0.0 not in reference or tau not in reference:
        return None
    loss = reference[0.0] - reference[tau]
    return None if loss < MIN_LOSS or math.isnan(value) else (value - reference[tau]) / loss


def recovery_markdown(
    rows: list[dict[str, Any]], families: list[tuple[str, str]], reference: str, twins: dict[str, str],
    taus: list[float], key: str = "ap@0.5",
) -> str:
    """A table: one line per (family, label), ``key`` at each tau with its bootstrap interval over
    test scenes (where logged), the recovery against ``reference`` and, for families in ``twins``,
    the own share against the twin."""
    ref = by_latency(rows, reference, key)
    head = "| " + " | ".join(["row", *[f"tau = {t:g}" for t in taus]]) + " |"
    lines = [head, "|---|" + "---:|" * len(taus)]
    for name, label in families:
        values = by_latency(rows, name, key)
        if not values:
            continue
        twin = by_latency(rows, twins[name], key) if name in twins else None
        low, high = by_latency(rows, name, f"{key}_lo"), by_latency(rows, name, f"{key}_hi")
        cells = []
        for tau in taus:
            value = values.get(float(tau))
            if value is None:
                cells.append("")
                continue
            parts = [f"{value:.1f}" + (f" [{low[float(tau)]:.1f}, {high[float(tau)]:.1f}]" if float(tau) in low else "")]
            recovered = share(value, ref, float(tau)) if name != reference else None
            if recovered is not None:
                parts.append(f"{100 * recovered:.0f} %")
            own = share(value, twin, float(tau)) if twin else None
            if own is not None:
                parts.append(f"own {100 * own:.0f} %")
            cells.append(" / ".join(parts))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
