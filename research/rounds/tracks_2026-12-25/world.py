"""The default world's validation scenes and grid, as every script of this round reads them."""

from hydra import compose, initialize_config_dir

from latcoop.core.searchpath import conf_root, register_search_path
from latcoop.run.build import build_datamodule


def val_scenes():
    """(scenes, grid) of ``data=default``'s validation split."""
    register_search_path()
    with initialize_config_dir(config_dir=str(conf_root()), version_base=None):
        datamodule = build_datamodule(compose("config", overrides=["data=default"]))
    return datamodule.load_split("val"), datamodule.world.grid
