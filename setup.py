"""What pyproject.toml cannot say: the top-level ``conf/`` ships inside the wheel as ``pegg/conf``.

The Hydra configs stay at the top of the repository (where researchers look for them) and are
package data of ``pegg.conf`` in a wheel, so the console scripts work from a plain
``pip install .`` (``pegg.cli.common.config_dir`` finds them in either place).
"""

from setuptools import find_packages, setup

setup(packages=[*find_packages("src"), "pegg.conf"])
