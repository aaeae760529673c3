"""Package discovery that pyproject.toml alone cannot say: src/ packages plus the top-level conf/.

pyproject.toml's ``[tool.setuptools]`` takes either ``packages = [...]`` (every subpackage by name,
to keep in step with src/ by hand) or ``packages.find`` (folders under ``where`` only, and conf/ is
not under src/), never both; here both are one line. Everything else lives in pyproject.toml.
"""

from setuptools import find_packages, setup

setup(packages=find_packages("src") + ["latcoop.conf"])
