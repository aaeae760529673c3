"""``latcoop zoo``: the checkpoints shipped with latcoop, each usable as ``ckpt_path=zoo:<name>``."""

from __future__ import annotations

from latcoop.model.zoo import PREFIX, entries


def print_zoo() -> None:
    """Per entry: its name, what it is, its parameters and size, and the command that trained it."""
    known = entries()
    if not known:
        print("This copy of latcoop ships no zoo (python -m latcoop.bench.zoo builds one from benchmark runs).")
        return
    print("Evaluate one with: latcoop test ckpt_path=zoo:<name> channel=fixed channel.tau=5\n")
    for name, entry in known.items():
        print(f"{PREFIX}{name}: {entry['what']}; {entry['parameters']:,} parameters, {entry['bytes'] / 1e6:.1f} MB")
        print(f"    trained by: {entry['trained_by']}")
    print(f"\n{len(known)} entries, {sum(e['bytes'] for e in known.values()) / 1e6:.1f} MB in all.")
