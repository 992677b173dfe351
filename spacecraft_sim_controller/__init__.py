"""The PD controller's import name in a source checkout.

The controller's code lives in ``controller/``; it installs as ``spacecraft_sim_controller``
(setup.py ``package_dir``), a name that cannot collide with another top-level ``controller``.
This file gives a checkout the same name: the package's path is ``controller/``, so
``python -m spacecraft_sim_controller.pd_controller`` runs the same module either way.
This directory is not installed.
"""
import os

__path__ = [os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'controller')]
