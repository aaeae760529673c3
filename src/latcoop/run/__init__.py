"""Running a job: ``latcoop fit``, ``test``, ``validate`` and ``predict``.

It owns the jobs (``tasks``), building the data module, model and trainer from a composed
configuration (``build``), checking a fit's configuration (``fit_config``), reading the
configuration stored with a checkpoint (``checkpoint_config``), run folders, resume and launchers
(``launch``) and the Lightning callbacks (``callbacks``). It may import every layer below it:
``reporting``, ``model`` and what they import.
"""
