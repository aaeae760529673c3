"""Stage-2 speed of a compensator variant against the default, as a ratio within one run.

    python research/probes/variant_speed.py --init runs/benchmark/train/disconet/checkpoints/last.ckpt compensator.lstm_stride=2
    python research/probes/variant_speed.py --init ... --base compensator.scales=1 compensator.scales=1 compensator.lstm_stride=2

Two copies of SyncNet's stage 2 on the same frozen DiscoNet (stage2_speed.stage2_config), the base
(``--base`` overrides, none by default) and the variant (the positional overrides). Four training
batches are stepped once by each to warm the feature caches, then three times more, the two
alternating (their order swapped every round), so a load that changes during the run weighs on
both alike. A step's time is its forward, losses and backward (stage2_speed.train_step).
"""

from __future__ import annotations

import argparse

import torch
from stage2_speed import adam, alternating_seconds, stage2_config, training_batches  # the script's own folder

from latcoop.run.build import build_model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--init", required=True, help="the trained DiscoNet checkpoint (stage 1)")
    parser.add_argument("--base", nargs="*", default=[], help="the base's config overrides")
    parser.add_argument("--precision", choices=("32-true", "bf16-mixed"), default="bf16-mixed")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("variant", nargs="+", help="the variant's config overrides")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    configs = [stage2_config(args.init, overrides=args.base), stage2_config(args.init, overrides=args.variant)]
    models = []
    for cfg in configs:
        torch.manual_seed(0)
        models.append(build_model(cfg).train())
    batches = training_batches(configs[0], 4)  # the same batches for both (the variants change the compensator only)
    base, variant = alternating_seconds(models, [adam(m) for m in models], batches, args.precision, args.rounds)
    print(
        f"{args.precision}, {args.threads} thread(s): base {' '.join(args.base) or '(defaults)'} "
        f"{base:.3f} s/step, variant {' '.join(args.variant)} {variant:.3f} s/step; "
        f"the variant is {base / variant:.2f}x the base's speed"
    )


if __name__ == "__main__":
    main()
