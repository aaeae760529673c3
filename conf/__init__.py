"""latcoop's Hydra configs (shipped inside the wheel as the package latcoop.conf)."""
