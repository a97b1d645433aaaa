"""Package list: everything under brdfval/, and plugins/ installed as ``brdfval_mitsuba``."""

from setuptools import find_packages, setup

setup(
    packages=[*find_packages(include=["brdfval", "brdfval.*"]), "brdfval_mitsuba"],
    package_dir={"brdfval_mitsuba": "plugins"},
)
