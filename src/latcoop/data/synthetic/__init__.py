"""The embedded synthetic V2X world as a latcoop data source (``data=tiny|default|calm|paper_grid``).

``dataset`` builds the collaborative samples (scene, t, ego) over the cached scenes of
``latcoop.data.world``, ``datamodule`` registers ``data/synthetic``.
"""

from latcoop.data.synthetic.datamodule import SyntheticDataModule

__all__ = ["SyntheticDataModule"]
