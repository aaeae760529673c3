"""Package discovery that pyproject.toml alone cannot say: src/ packages plus the top-level conf/."""

from setuptools import find_packages, setup

setup(packages=find_packages("src") + ["latcoop.conf"])
