"""What every probe of this round starts from: a checkpoint's model in evaluation mode on N
validation batches (``N``, default 10) of the default world at a fixed tau, from the command line
``<checkpoint> <tau> [overrides]``."""

import os
import sys

import torch
from hydra import compose, initialize_config_dir

from latcoop.core.searchpath import conf_root, register_search_path
from latcoop.run.build import build_datamodule, build_model

BEV_FLOW = ["experiment=bev_flow", "model.init_from=null", "model.freeze=[]"]


def frozen_model(base: list[str] = BEV_FLOW):
    """(model, batches, tau) for ``sys.argv``; ``base`` composes the model (bev_flow's by default)."""
    register_search_path()
    ckpt, tau = sys.argv[1], sys.argv[2]
    with initialize_config_dir(config_dir=str(conf_root()), version_base=None):
        cfg = compose("config", overrides=[*base, "channel=fixed", f"channel.tau={tau}", *sys.argv[3:]])
    model = build_model(cfg).eval()
    # strict=False: a compensator with no weights of its own (box_flow) on a DiscoNet's checkpoint
    model.load_state_dict(torch.load(ckpt, map_location="cpu", weights_only=False)["state_dict"], strict=False)
    datamodule = build_datamodule(cfg)
    datamodule.setup("validate")
    return model, [b for _, b in zip(range(int(os.environ.get("N", 10))), datamodule.val_dataloader())], int(tau)
