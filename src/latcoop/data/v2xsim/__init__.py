"""V2X-Sim (coperception-preprocessed detection data) as a latcoop data source (``data=v2xsim``).

``format`` reads one agent/keyframe file, ``layout`` finds a scene's files, ``convert`` turns a
scene into the shared scene schema (cached), ``dataset`` adds presence masks and per-agent ground
truth to the shared sample builder, ``datamodule`` registers ``data/v2xsim``.
"""

from latcoop.data.v2xsim.datamodule import V2XSimDataModule

__all__ = ["V2XSimDataModule"]
