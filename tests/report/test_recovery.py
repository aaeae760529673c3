"""Recovery and own-share tables from report rows, checked against hand-computed ratios."""

from latcoop.evaluation.recovery import recovery_markdown, share


def row(family: str, tau: float, ap: float, **extra) -> dict:
    return {"run": f"{family}/{int(tau)}_channel.tau={int(tau)}", "channel": "fixed", "latency": tau, "ap@0.5": ap, **extra}


ROWS = [
    row("disconet", 0, 0.76), row("disconet", 5, 0.52),
    row("comp", 0, 0.80, **{"ap@0.5_lo": 0.78, "ap@0.5_hi": 0.82}), row("comp", 5, 0.70),
    row("comp_bypassed", 0, 0.80), row("comp_bypassed", 5, 0.50),
]


def test_share_is_the_won_back_fraction_and_blank_without_a_loss():
    assert share(70.0, {0.0: 76.0, 5.0: 52.0}, 5.0) == (70 - 52) / (76 - 52)
    assert share(70.0, {0.0: 76.0, 5.0: 75.5}, 5.0) is None  # half a point of loss says nothing
    assert share(70.0, {5.0: 52.0}, 5.0) is None


def test_table_gives_recovery_own_share_and_interval():
    text = recovery_markdown(ROWS, [("disconet", "DiscoNet"), ("comp", "Comp")], "disconet", {"comp": "comp_bypassed"}, [0, 5])
    lines = text.splitlines()
    assert lines[2] == "| DiscoNet | 76.0 | 52.0 |"
    # recovery (70 - 52) / (76 - 52) = 75 %; own (70 - 50) / (80 - 50) = 67 %
    assert lines[3] == "| Comp | 80.0 [78.0, 82.0] | 70.0 / 75 % / own 67 % |"
