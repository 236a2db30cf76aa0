"""Packaging beyond pyproject.toml: the repository's top-level data folders go into the wheel.

``migrations/``, ``frontend/`` and ``study_protocols/`` stay where they are in the repository and
travel as package data of ``app._shipped.<folder>`` (``app.resources`` finds them either way).
pyproject.toml cannot add packages by a mapping to the ones it finds, hence this file.
"""

from setuptools import find_packages, setup

SHIPPED = {f"app._shipped.{name}": name for name in ("migrations", "frontend", "study_protocols")}

setup(
    packages=find_packages(include=["app", "app.*"]) + list(SHIPPED),
    package_dir=SHIPPED,
    package_data={
        "app.afs": ["data/**/*"],
        "app": ["locale/*/LC_MESSAGES/*.po"],
        "app._shipped.migrations": ["*.mako", "versions/*.py"],
        "app._shipped.frontend": ["**/*"],
        "app._shipped.study_protocols": ["*.yaml"],
    },
    exclude_package_data={"": ["**/__pycache__/*", "*.pyc"]},
)
