"""Config files of the plugin: compensator/linear.yaml, fuser/gated.yaml."""
