"""The core: what every layer may use and that imports no other layer of latcoop.

It owns the records passed between stages (``records``: CollabBatch, Detections, Compensated), the
component contracts (``contracts``), the registry and plugin discovery (``registry``, ``plugins``,
``searchpath``, ``presets``), the errors users see (``errors``), atomic files (``files``), console
logging (``console``) and small tensor operations shared by components (``tensors``,
``resample``). It may import only the standard library, torch and the configuration libraries.
"""
