"""The model: what turns a batch into detections and losses.

It owns the LightningModule (``detector``), one pipeline per fusion stage (``pipelines``), the
losses (``losses``, ``flow_loss``), the optimiser (``optim``), the feature cache, the component
pairing rules (``pairing``), loading checkpoints (``checkpoints``) and the prediction records a
predict step writes (``predictions``). It may import ``evaluation``, ``components``, ``data``,
``latency``, ``geometry`` and ``core``; never ``run``, ``reporting``, ``bench`` or ``cli``.
"""
