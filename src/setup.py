"""Build script of the gt_fdi core: metadata lives in pyproject.toml; this file only declares
the compiled plant kernel (plain C, loaded with ctypes, no Python C API)."""

from setuptools import setup

setup()
