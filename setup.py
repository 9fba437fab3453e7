"""Package discovery only; all metadata lives in pyproject.toml.

The top-level ``configs/`` folder is mapped to the package ``tentarl.configs`` so that it is
carried by regular (non-editable) installs and found through ``pkg://tentarl.configs``.
"""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["tentarl", "tentarl.*"]) + ["tentarl.configs"],
    package_dir={"tentarl.configs": "configs"},
)
