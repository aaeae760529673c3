"""Pictures of what a detector sees: BEV frames with detections coloured by their AP outcome,
side by side across runs (no latency, stale, compensated), and animations of a scene
(``latcoop show``), all drawn from a run's saved predictions (``latcoop predict``)."""
