"""An example latcoop plugin. Keep this file light: latcoop may import it to find the configs."""
